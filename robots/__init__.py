"""The robot files shipped with analyser: one robot per file, each defining make(**geometry) -> Robot."""
