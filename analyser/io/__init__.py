"""What touches files or the screen: figures, drawings of the manipulator, exports, progress, the CLI."""
