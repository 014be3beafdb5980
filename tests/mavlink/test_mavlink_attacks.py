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


LINE = 'airport = "KLAF"\n[route]\nline = [[-1122.8, 174.5], [-1024.3, 157.2]]\n[output]\nplots = false\n'


@pytest.mark.parametrize("flags, words", [
    (["--mavlink", "udpout:10.0.0.1:14550"], "not loopback"),
    (["--mavlink", "udpin:0.0.0.0:14550"], "listens on every interface"),
    (["--mavlink", "bogus:x"], "unknown link"),
    (["--realtime", "nan"], "--realtime nan: expected a factor from 0.01 to 1000"),
    (["--realtime", "1e-300"], "--realtime 1e-300: expected a factor from 0.01 to 1000"),
    (["--realtime", "inf"], "--realtime inf: expected a factor"),
    (["--mavlink-sysid", "0", "--mavlink", "udpout:127.0.0.1:14550"], "--mavlink-sysid 0"),
    (["--mavlink-rate", "FOO=5", "--mavlink", "udpout:127.0.0.1:14550"], "unknown message"),
])
def test_run_check_refuses_the_streaming_options_a_run_would_refuse(tmp_path, capsys, flags, words):
    path = tmp_path / "s.toml"
    path.write_text(LINE)
    for check in (["--check"], ["--out", str(tmp_path / "out")]):
        assert main(["run", str(path), *check, *flags]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and words in err[0] and "Traceback" not in err[0], err
    assert not (tmp_path / "out").exists()  # refused before anything was built or written


def test_run_check_with_a_loopback_stream_would_run(tmp_path, capsys):
    path = tmp_path / "s.toml"
    path.write_text(LINE)
    assert main(["run", str(path), "--check", "--mavlink", "udpout:127.0.0.1:14550", "--realtime", "2"]) == 0
    assert ": ok: " in capsys.readouterr().out
