"""Seeded fuzzing of the command line: malformed mazes, configs and argument vectors."""
