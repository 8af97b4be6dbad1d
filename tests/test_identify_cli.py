"""``nlhinf identify``: outputs all or nothing, no traceback for bad input, the campaign file loads."""

from __future__ import annotations

import nlhinf
from nlhinf.cli import main
from nlhinf.identify import synthetic_log


def test_identify_writes_its_files_and_a_campaign_that_loads(tmp_path, capsys):
    truth = nlhinf.TwoLinkArm(m11=9.0)
    s = synthetic_log(truth, nlhinf.LuGreFriction(), duration=6.0, seed=1)
    s.log.to_csv(tmp_path / "log.csv")
    out = tmp_path / "out"
    assert main(["identify", str(tmp_path / "log.csv"), "--inertia", "--friction", "lugre", "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["campaign.toml", "parameters.json", "report.md", "torque.png"]
    campaign = nlhinf.load_campaign(out / "campaign.toml")
    # the [uncertain] box holds the identified m11 (truth 9.0) and both Coulomb levels
    lo, hi = campaign.parameters["arm.m11"].lo, campaign.parameters["arm.m11"].hi
    assert lo < hi and abs(0.5 * (lo + hi) - 9.0) < 0.1
    assert {"friction.fc[0]", "friction.fc[1]"} <= set(campaign.parameters)
    # a second run without --force replaces nothing
    before = (out / "report.md").read_bytes()
    assert main(["identify", str(tmp_path / "log.csv"), "--out", str(out)]) == 2
    assert "exists; not replaced without --force" in capsys.readouterr().err
    assert (out / "report.md").read_bytes() == before


def test_bad_logs_are_one_line_errors_with_exit_2(tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    bad.write_text("t,q_1,q_2,tau_1,tau_2\n" + "\n".join(f"{k * 1e-3},0,0,0,0" for k in range(300)) + "\n0.1,0,0,0,0\n")
    assert main(["identify", str(bad), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("nlhinf identify: error: column t=") and "Traceback" not in err
    assert main(["identify", str(tmp_path / "none.csv"), "--out", str(tmp_path / "o")]) == 2
    assert "none.csv': no such log file" in capsys.readouterr().err
    assert main(["identify", str(bad), "--friction", "stiction", "--out", str(tmp_path / "o")]) == 2
    assert "invalid choice" in capsys.readouterr().err
    assert main(["identify", str(bad), "--holdout", "0.9", "--out", str(tmp_path / "o")]) == 2
    assert "--holdout=0.9: must be a fraction in [0.1, 0.5]" in capsys.readouterr().err
    assert main(["identify", str(bad), "--robot", "no-such.urdf", "--out", str(tmp_path / "o")]) == 2
    assert "--robot='no-such.urdf': no such file" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_a_static_fit_alone_writes_no_campaign_file_and_says_why(tmp_path, capsys):
    """A campaign runs nlhinf plants (Dahl or LuGre friction): with only a static model fitted,
    identify writes its report without campaign.toml instead of failing at the write."""
    s = synthetic_log(nlhinf.TwoLinkArm(), nlhinf.LuGreFriction(), duration=6.0, seed=2)
    s.log.to_csv(tmp_path / "log.csv")
    out = tmp_path / "out"
    assert main(["identify", str(tmp_path / "log.csv"), "--friction", "coulomb-viscous", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert sorted(p.name for p in out.iterdir()) == ["parameters.json", "report.md", "torque.png"]
    assert "no campaign.toml: a campaign runs a dynamic friction model" in text
