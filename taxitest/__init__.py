"""taxitest: a testbed for safe autonomous aircraft taxiing (MPC-CBF and PID-CBF on a unicycle model,
driving either that unicycle or a JSBSim aircraft on its gear)."""

__version__ = "0.1.0"
