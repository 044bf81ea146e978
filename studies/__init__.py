"""The laboratory: one folder per question answered with chatter-gym (not installed; see README.md)."""
