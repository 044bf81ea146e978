"""A study of chatter-gym: see README.md beside this file."""
