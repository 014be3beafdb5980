"""What each log.csv column means and in which unit: the README's "columns" section and the
columns.csv written beside every log (with the run's own units of u_F and u_τ filled in).

Units of the controller's model depend on the aircraft descriptor (Aircraft.input_units): "{F}" and
"{T}" below stand for the force and torque units, N and N m for the paper's unicycle, m/s² and
rad/s² for aircraft calibrated per unit mass.
"""

from __future__ import annotations

import csv
import io
from pathlib import Path

# name: (unit, meaning); one row per control step
COLUMNS: dict[str, tuple[str, str]] = {
    "t": ("s", "run time of the control step"),
    "x": ("m", "tracked point east of the airport reference (JSBSim: the main-gear midpoint)"),
    "y": ("m", "tracked point north of the airport reference"),
    "vx": ("m/s", "velocity east"),
    "vy": ("m/s", "velocity north"),
    "theta": ("rad", "heading, counter-clockwise from east, continuous (no 2π jumps)"),
    "omega": ("rad/s", "yaw rate, counter-clockwise positive"),
    "speed": ("m/s", "‖v‖, also when moving backwards (along the nose: vx cos θ + vy sin θ)"),
    "x_est": ("m", "x as the controller was given it (the estimate with sensors, else the truth)"),
    "y_est": ("m", "y as the controller was given it"),
    "theta_est": ("rad", "θ as the controller was given it"),
    "speed_est": ("m/s", "‖v‖ as the controller was given it"),
    "u_F": ("{F}", "commanded force along the heading (0 while the tug has the aircraft)"),
    "u_tau": ("{T}", "commanded yaw torque (0 while the tug has the aircraft)"),
    "x_ref": ("m", "p_ref(t) east: the pushback path while towed, the taxi start during the hold"),
    "y_ref": ("m", "p_ref(t) north"),
    "theta_ref": ("rad", "reference heading of the aircraft (while towed: opposite to the motion)"),
    "h_ref": ("m²", "corridor barrier ½(w² − ‖p − p_ref(t)‖²) at the control step; < 0: outside"),
    "h_obs_min": ("m²", "smallest obstacle barrier ½(‖p − p_o‖² − Δ²) at the control step; empty: no obstacles"),
    "h_ref_min_hold": ("m²", "smallest h_ref over the plant steps of the control hold (what the verdict uses)"),
    "h_obs_min_hold": ("m²", "smallest obstacle barrier over the plant steps of the hold"),
    "violation_s": ("s", "plant time in the hold with a barrier < 0"),
    "cross_track": ("m", "signed distance to the path of the current phase, left of the motion positive"),
    "tracking_error": ("m", "‖p − p_ref(t)‖ at the control step (the corridor barrier's distance)"),
    "solve_ms": ("ms", "wall time of the controller step (empty while the tug has the aircraft)"),
    "status": ("-", "solver or policy status; pushback / hold while the tug has the aircraft"),
    "feasible": ("0/1", "every CBF row met without slack"),
    "slack": ("m²/s² (discrete CBF: m²)", "largest slack on a CBF row of the prediction (k ≥ 1), in the row's own "
              "units (the solver's scaled rows divided back); 0: none needed; empty: the solve failed"),
    "slack_applied": ("m²/s² (discrete CBF: m²)", "largest slack on a CBF row of the applied input (k = 0; PID-CBF: "
                      "the filter's remaining violation); > 0: the command sent needed slack"),
    "correction": ("{F}", "‖u − u_nominal‖ of a safety filter (PID-CBF)"),
    "active": ("-", "names of the barriers whose condition was binding"),
    "phase": ("-", "pushback (towed) | hold (braked, tug gone) | taxi (the controller drives)"),
    "robustness_min_hold": ("m", "least safety margin over the plant steps of the hold: min(w − |p − p_ref(t)|, "
                            "|p − o_i| − Δ_i); negative is a violation, −inf a value that was not finite"),
    "iterations": ("-", "the step's SQP rounds (Clarabel MPC-CBF) or IPOPT iterations; 0 for PID-CBF"),
    # plant values (raw_<name>); only the plant's own appear
    "raw_u_F_applied": ("{F}", "unicycle: u_F after the actuator bounds"),
    "raw_u_tau_applied": ("{T}", "unicycle: u_τ after the actuator bounds"),
    "raw_d_x": ("{F}", "unicycle: disturbance force east"),
    "raw_d_y": ("{F}", "unicycle: disturbance force north"),
    "raw_tug_force": ("{F}", "unicycle: the tug's force (towed runs)"),
    "raw_tug_torque": ("{T}", "unicycle: the tug's torque (towed runs)"),
    "raw_tug_force_n": ("N", "JSBSim: the tug's force at the nose gear along the nosewheel, negative pushing back"),
    "raw_throttle": ("0..1", "JSBSim: throttle command, engine 0"),
    "raw_brake_left": ("0..1", "JSBSim: left brake command"),
    "raw_brake_right": ("0..1", "JSBSim: right brake command"),
    "raw_steer_cmd": ("-1..1", "JSBSim: nosewheel steering command, right positive"),
    "raw_steer_deg": ("deg", "JSBSim: nosewheel angle, right positive"),
    "raw_lat": ("deg", "JSBSim: CG latitude"),
    "raw_lon": ("deg", "JSBSim: CG longitude"),
    "raw_psi_deg": ("deg", "JSBSim: true heading, clockwise from north"),
    "raw_speed": ("m/s", "JSBSim: body speed along the nose (negative backwards)"),
    "raw_ground_speed": ("m/s", "JSBSim: CG ground speed"),
    "raw_thrust_n": ("N", "JSBSim: total engine thrust"),
    "raw_wind_fx_n": ("N", "JSBSim: wind load along the body x axis (side_force, constant_force models)"),
    "raw_wind_fy_n": ("N", "JSBSim: wind load along the body y axis (right positive)"),
    "raw_a_model": ("m/s²", "JSBSim adapter: the model's commanded acceleration (u_F − f0 u)/m"),
    "raw_u_ref": ("m/s", "JSBSim adapter: the speed the inner loop tracks"),
    "raw_omega_ref": ("rad/s", "JSBSim adapter: the yaw rate the inner loop tracks"),
    "raw_accel": ("m/s²", "JSBSim: measured acceleration along the nose"),
    "raw_wow_0": ("0/1", "JSBSim: gear unit 0 (nose) on the ground"),
    "raw_wow_1": ("0/1", "JSBSim: gear unit 1 on the ground"),
    "raw_wow_2": ("0/1", "JSBSim: gear unit 2 on the ground"),
}


def describe(name: str, units: tuple[str, str]) -> tuple[str, str]:
    """(unit, meaning) of a column with the model's (force, torque) units filled in; unknown plant
    values get an empty unit and say so."""
    unit, meaning = COLUMNS.get(name, ("", "plant value, not documented"))
    return unit.replace("{F}", units[0]).replace("{T}", units[1]), meaning


def columns_text(header: list[str], units: tuple[str, str]) -> str:
    """columns.csv's text: column, unit, meaning for each column of a log, in its order."""
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(["column", "unit", "meaning"])
    for name in header:
        writer.writerow([name, *describe(name, units)])
    return out.getvalue()


def write_columns(path: Path, header: list[str], units: tuple[str, str]) -> Path:
    """columns.csv beside a log (see columns_text)."""
    Path(path).write_text(columns_text(header, units), encoding="utf-8")
    return Path(path)


def markdown_table() -> str:
    """The README's columns section body ({F}, {T}: the model's force and torque units)."""
    rows = ["| column | unit | meaning |", "|---|---|---|"]
    rows += [f"| `{name}` | {unit} | {meaning} |" for name, (unit, meaning) in COLUMNS.items()]
    return "\n".join(rows)
