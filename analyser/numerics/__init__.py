"""Compiled kinematics (casadi -> C), interval enclosures, the DKM homotopy, and the on-disk caches."""
