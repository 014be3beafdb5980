"""What the HIL server and its client would silently leave out is refused: the server sends the plant's
true state, so a scenario with noisy sensors cannot be served (its noise and estimator would not apply)."""

import pytest

pytest.importorskip("pymavlink")

from taxitest.cli import main  # noqa: E402

NOISY = ('airport = "KLAF"\n[route]\nline = [[-1122.8, 174.5], [-1024.3, 157.2]]\n'
         '[sensors]\ntype = "noisy"\ngnss_sigma_m = 0.5\n')


@pytest.mark.parametrize("command, link", [("serve", "tcpin:127.0.0.1:4999"), ("hil-client", "tcp:127.0.0.1:4999")])
def test_noisy_sensors_over_hil_are_refused_not_ignored(tmp_path, capsys, command, link):
    path = tmp_path / "s.toml"
    path.write_text(NOISY)
    assert main([command, str(path), "--link", link]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"taxitest: error: {path}: key sensors.type: "), err
    assert "true state" in err[0] and 'expected type = "perfect"' in err[0], err


def test_noisy_sensors_given_by_set_name_the_flag(tmp_path, capsys):
    path = tmp_path / "s.toml"
    path.write_text(NOISY.split("[sensors]")[0])
    assert main(["serve", str(path), "--link", "tcpin:127.0.0.1:4999", "--set", 'sensors.type="noisy"']) == 2
    assert capsys.readouterr().err.startswith('taxitest: error: --set sensors.type="noisy": key sensors.type: ')
