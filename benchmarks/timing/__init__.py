"""Speeds, measured side by side in one run: the control step, start-up, compiling, reading files,
the simulators."""
