"""A truth that follows the EKF's own process model (unicycle + white acceleration noise), for consistency tests."""

import math

import numpy as np

from taxitest.dynamics import ModelParams, rk4_step, state_from_pose
from taxitest.interfaces import PlantState
from taxitest.perception import Perception
from taxitest.sensors import SensorSpec

PARAMS = ModelParams(mass=1.0, yaw_inertia=1.0, friction=0.3, force_min=-3.0, force_max=3.0,
                     torque_min=-10.0, torque_max=10.0)
NOISY = SensorSpec(kind="noisy", gnss_bias_walk=0.05)


def run(spec: SensorSpec = NOISY, seed: int = 0, seconds: float = 200.0, dt: float = 0.01, control_dt: float = 0.1,
        truth_noise: float = 1.0):
    """Drive a noisy unicycle with a speed/heading loop on the estimate; returns per control step
    (t, truth (6,), estimate (6,), covariance (6, 6) or None). truth_noise scales the truth's process noise
    against the one the filter assumes (1: the filter's model is right)."""
    rng = np.random.default_rng(np.random.SeedSequence([seed, 99]))
    x = state_from_pose(0.0, 0.0, 0.3, 0.0)
    perception = Perception(spec, PARAMS, dt, seed)
    perception.reset(PlantState(0.0, x.copy()))
    hold = int(round(control_dt / dt))
    sa = truth_noise * spec.accel_noise / math.sqrt(dt)
    sw = truth_noise * spec.yaw_accel_noise / math.sqrt(dt)
    out = []
    u = np.zeros(2)
    for k in range(int(round(seconds / dt))):
        t = k * dt
        if k % hold == 0:
            est = perception.measure(t, PlantState(t, x.copy()))
            cov = perception.covariance
            out.append((t, x.copy(), est, None if cov is None else cov[:6, :6].copy()))
            speed = est[2] * math.cos(est[4]) + est[3] * math.sin(est[4])
            heading_ref = 0.3 + 0.8 * math.sin(2 * math.pi * t / 60.0)
            err = (heading_ref - est[4] + math.pi) % (2 * math.pi) - math.pi
            u = np.array([0.3 * 3.0 + 1.0 * (3.0 - speed), 2.0 * err - 2.0 * est[5]])
        applied = np.clip(u, [PARAMS.force_min, PARAMS.torque_min], [PARAMS.force_max, PARAMS.torque_max])
        noise = rng.standard_normal(3)
        d = (PARAMS.mass * sa * noise[0], PARAMS.mass * sa * noise[1])
        x = rk4_step(x, applied + np.array([0.0, PARAMS.yaw_inertia * sw * noise[2]]), dt, PARAMS, d)
        perception.observe(u, PlantState(t + dt, x.copy()))
    return out


def anees(runs: list) -> np.ndarray:
    """Average NEES over Monte Carlo runs at each control step (Bar-Shalom's ANEES)."""
    return np.mean([[nees(tr, es, P) for _, tr, es, P in out] for out in runs], axis=0)


def nees(truth: np.ndarray, est: np.ndarray, cov: np.ndarray) -> float:
    e = truth - est
    e[4] = (e[4] + math.pi) % (2 * math.pi) - math.pi
    return float(e @ np.linalg.solve(cov, e))
