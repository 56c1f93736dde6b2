"""obu_sim."""
