"""Controllers on the unicycle model: MPC-CBF linearised and solved by Clarabel (mpc_cbf) or nonlinear and solved
by IPOPT (nonlinear_mpc_cbf; CasADi, optional), the parts both share (mpc_parts), and the PID-CBF baseline (pid_cbf)."""
