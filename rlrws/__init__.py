"""rlrws."""
