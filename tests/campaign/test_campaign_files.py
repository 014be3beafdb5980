"""Campaign files are read strictly, and every value is checked by the scenario's own rules before any run."""

import subprocess
import sys

import pytest
from campaign_helpers import campaign_text

from taxitest.campaign.plan import make_plan
from taxitest.campaign.spec import load_campaign
from taxitest.errors import InputError

FORCE = '[parameters."disturbance.force[0]"]\nuniform = [-3.0, 0.0]\n'


@pytest.mark.parametrize(
    "text, words",
    [
        (campaign_text("klaf_mpc_crosswind.toml", FORCE, extra="sampels = 3\n"), ["unknown key sampels", "'samples'"]),
        (campaign_text("klaf_mpc_crosswind.toml", FORCE, method="montecarlo"), ["method", "'grid'"]),
        (campaign_text("klaf_mpc_crosswind.toml", FORCE, method="grid", samples=None), ["grid needs values"]),
        (campaign_text("klaf_mpc_crosswind.toml", FORCE, method="grid", samples=4), ["samples", "every combination"]),
        (campaign_text("klaf_mpc_crosswind.toml", FORCE, samples=None), ["samples", "missing"]),
        (
            campaign_text("klaf_mpc_crosswind.toml", '[parameters."controller.horizon"]\nvalues = [10, 20]\n'),
            ["controller.horizon", "grid axes", "choice"],
        ),
        (
            campaign_text("klaf_mpc_crosswind.toml", '[parameters."disturbance.force[0]"]\nuniform = [0.0, -3.0]\n'),
            ["disturbance.force[0]", "lo < hi"],
        ),
        (
            campaign_text("klaf_mpc_crosswind.toml", '[parameters."disturbance.force[0]"]\nuniform = [nan, 1.0]\n'),
            ["disturbance.force[0]", "finite"],
        ),
        (
            campaign_text("klaf_mpc_crosswind.toml", '[parameters."disturbance.force[0]"]\nuniform = [-inf, 1.0]\n'),
            ["finite"],
        ),
        (
            campaign_text("klaf_mpc_crosswind.toml", '[parameters."controller.w"]\nloguniform = [0.0, 8.0]\n'),
            ["controller.w", "0 < lo < hi"],
        ),
        (
            campaign_text("klaf_mpc_crosswind.toml", '[parameters."controller.w"]\nnormal = [8.0, -1.0]\n'),
            ["controller.w", "sigma"],
        ),
        (
            campaign_text(
                "klaf_mpc_crosswind.toml", '[parameters."controller.w"]\nuniform = [1.0, 8.0]\nchoice = [1.0]\n'
            ),
            ["exactly one of"],
        ),
        (campaign_text("klaf_mpc_crosswind.toml", '[parameters."controller.w"]\nchoice = []\n'), ["1 to"]),
        (
            campaign_text("klaf_mpc_crosswind.toml", '[parameters."controller..w"]\nchoice = [1.0]\n'),
            ["not a scenario key"],
        ),
        (campaign_text("klaf_mpc_crosswind.toml", "[parameters]\n"), ["no parameters"]),
        (campaign_text("no_such.toml", FORCE), ["scenario", "no such file"]),
        (campaign_text("klaf_mpc_crosswind.toml", FORCE, name="../escape"), ["name"]),
        (
            campaign_text("klaf_mpc_crosswind.toml", FORCE, extra='[report]\nmap = ["disturbance.force[0]", "x"]\n'),
            ["report.map"],
        ),
    ],
)
def test_bad_campaign_files_are_one_line_naming_the_key(write_campaign, text, words):
    path = write_campaign(text)
    with pytest.raises(InputError) as err:
        load_campaign(path)
    message = str(err.value)
    assert str(path) in message and "\n" not in message
    for word in words:
        assert word in message, (word, message)


@pytest.mark.parametrize(
    "parameters, words",
    [
        # a key the scenario does not have, with the nearest one
        ('[parameters."controller.horizn"]\nuniform = [5, 30]\n', ["controller.horizn", "'horizon'"]),
        ('[parameters."obstacles[0].offset"]\nuniform = [1.0, 2.0]\n', ["obstacles[0]"]),
        ('[parameters."disturbance.force[2]"]\nuniform = [1.0, 2.0]\n', ["force[2]"]),
        # values outside the scenario's own ranges: the ends of a range, every choice
        (
            '[parameters."controller.horizon"]\nuniform = [5, 500]\n',
            ["controller.horizon", "500", "out of range", "200"],
        ),
        ('[parameters."controller.observer_gain"]\nchoice = [0.0, 1.5]\n', ["controller.observer_gain", "1.5"]),
        ('[parameters."controller.type"]\nchoice = ["mpc", "pid_cbf"]\n', ["controller.type", "'mpc'"]),
        ('[parameters."controller.type"]\nuniform = [0.0, 1.0]\n', ["controller.type", "choice"]),
        ('[parameters."controller.horizon"]\nchoice = [2.5]\n', ["controller.horizon", "integer"]),
        # a normal without bounds on a bounded key: the drawn values themselves are refused
        (
            '[parameters."controller.observer_gain"]\nnormal = [0.9, 0.5]\n',
            ["controller.observer_gain", "out of range"],
        ),
    ],
)
def test_values_the_scenario_refuses_are_caught_before_any_run(write_campaign, monkeypatch, parameters, words):
    import taxitest.campaign.worker as worker

    monkeypatch.setattr(worker, "run_job", lambda job: pytest.fail("a sample ran"))
    path = write_campaign(campaign_text("klaf_mpc_crosswind.toml", parameters, samples=20))
    with pytest.raises(InputError) as err:
        make_plan(load_campaign(path))
    message = str(err.value)
    assert str(path) in message and "\n" not in message
    for word in words:
        assert word in message, (word, message)


def test_values_refused_only_once_built_are_caught_before_any_run(write_campaign):
    """An obstacle placed past the end of the route shows only when the route is built."""
    path = write_campaign(
        campaign_text(
            "klaf_mpc_crosswind_obstacles.toml", '[parameters."obstacles[1].at_sample"]\nuniform = [100, 5000]\n'
        )
    )
    with pytest.raises(InputError) as err:
        make_plan(load_campaign(path))
    assert 'parameters."obstacles[1].at_sample" = 5000' in str(err.value)
    assert "past the end of the reference" in str(err.value)


def test_sweep_command_reports_bad_input_as_one_line_and_exit_2(write_campaign, tmp_path):
    path = write_campaign(
        campaign_text("klaf_mpc_crosswind.toml", '[parameters."controller.horizn"]\nuniform = [5, 30]\n')
    )
    result = subprocess.run(
        [sys.executable, "-m", "taxitest", "sweep", str(path), "--out", str(tmp_path / "out")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in result.stderr, result.stderr
    assert "controller.horizn" in lines[0] and str(path) in lines[0]
    assert not (tmp_path / "out").exists()


def test_fixed_overrides_and_integer_keys(write_campaign):
    path = write_campaign(
        campaign_text(
            "klaf_mpc_crosswind.toml",
            '[parameters."controller.horizon"]\nuniform = [5, 30]\n'
            '[parameters."disturbance.force[1]"]\nnormal = [0.0, 1.0]\nmin = -0.5\nmax = 0.5\n',
        )
    )
    plan = make_plan(load_campaign(path))
    assert len(plan.samples) == 10
    for s in plan.samples:
        assert isinstance(s.params["controller.horizon"], int) and 5 <= s.params["controller.horizon"] <= 30
        assert s.data["controller"]["horizon"] == s.params["controller.horizon"]
        assert -0.5 <= s.data["disturbance"]["force"][1] <= 0.5 and s.data["disturbance"]["force"][0] == -1.5
        assert s.data["route"]["to"] == "HS 05/23 A#24"
    assert len({s.digest for s in plan.samples}) == 10


def test_a_parameter_of_the_controller_type_leaves_out_the_base_types_options(write_campaign):
    """The retype rule of --set (taxitest.scenario.schema.drop_replaced_options) for a campaign's parameter: a
    PID-CBF sample of an MPC scenario runs PID-CBF with the shared keys (w, alpha) of the base and no MPC key."""
    path = write_campaign(
        campaign_text("klaf_mpc_crosswind.toml", '[parameters."controller.type"]\nchoice = ["mpc_cbf", "pid_cbf"]\n',
                      samples=12)
    )
    plan = make_plan(load_campaign(path))
    kinds = {s.data["controller"]["type"]: s.data["controller"] for s in plan.samples}
    assert set(kinds) == {"mpc_cbf", "pid_cbf"}
    assert kinds["mpc_cbf"]["horizon"] == 20 and "pid" not in kinds["mpc_cbf"]
    assert "horizon" not in kinds["pid_cbf"] and "q_diag" not in kinds["pid_cbf"] and "pid" in kinds["pid_cbf"]
    pid, mpc = kinds["pid_cbf"], kinds["mpc_cbf"]
    assert pid["w"] == mpc["w"] and pid["alpha_ref"] == mpc["alpha_ref"]
