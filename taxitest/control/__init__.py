"""Controllers on the unicycle model: MPC-CBF (mpc_cbf) and the PID-CBF baseline (pid_cbf)."""
