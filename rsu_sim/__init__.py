"""rsu_sim."""
