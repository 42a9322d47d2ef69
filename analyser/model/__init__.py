"""The robot: its symbolic declaration (`Robot`), validation, robot files, symbolic derivations."""
