"""On-line learning: the one interaction loop, its critic and exploration, checkpoints, and the learners on it."""
