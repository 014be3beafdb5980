"""Plants the controller drives: the unicycle model (here) and JSBSim (imported lazily by its own module)."""
