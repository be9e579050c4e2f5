"""``vinkit ekf``: JSON layout of the issue, help, and clear errors on bad arguments."""

from __future__ import annotations

import json

import pytest

from vinkit.cli.main import main

KEYS = {"dist_err_slope_m_per_s", "final_dist_err_m", "roll_pitch_err_slope_deg_per_s"}


def test_compare_json_has_the_issue_keys_and_the_bound(capsys, tmp_path):
    png = tmp_path / "fig.png"
    assert main(["ekf", "compare", "--protocol", "icra", "--trials", "2", "--seed", "3",
                 "--duration", "3", "--json", "--plot", str(png)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) == {"observable_ekf", "full_ekf", "cramer_rao_bound"}
    for name in ("observable_ekf", "full_ekf"):
        assert set(out[name]) == KEYS
        assert all(isinstance(v, float) for v in out[name].values())
    assert set(out["cramer_rao_bound"]) == KEYS | {"speed_err_slope_m_per_s"}
    assert png.stat().st_size > 10_000


def test_compare_text_output(capsys):
    assert main(["ekf", "compare", "--protocol", "fnt", "--trials", "1", "--duration", "2", "--quiet"]) == 0
    text = capsys.readouterr().out
    assert "observable_ekf" in text and "full_ekf" in text and "mean NEES" in text
    assert "Cramer-Rao bound" in text


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["ekf", "init-study", "--scale-error", "abc", "--trials", "1"], "--scale-error"),
        (["ekf", "init-study", "--attitude-error", "-1", "--trials", "1"], "--attitude-error"),
    ],
)
def test_bad_arguments_exit_2_with_a_message(argv, message, capsys):
    assert main(argv) == 2
    assert message in capsys.readouterr().err


def test_argparse_rejects_nonpositive_trials(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["ekf", "compare", "--trials", "0"])
    assert exc.value.code == 2
    assert "positive integer" in capsys.readouterr().err


def test_help_lists_both_subcommands(capsys):
    with pytest.raises(SystemExit):
        main(["ekf", "--help"])
    out = capsys.readouterr().out
    assert "compare" in out and "init-study" in out


def test_init_study_json_has_exactly_the_issue_keys(capsys, tmp_path):
    png = tmp_path / "fig.png"
    assert main(["ekf", "init-study", "--scale-error", "0.2", "--attitude-error", "4", "--trials", "1",
                 "--duration", "1.5", "--json", "--plot", str(png)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) == {"cases", "closed_form_initial_error"}
    assert [(c["scale_error"], c["attitude_error_deg"]) for c in out["cases"]] == [(0.0, 4.0), (0.2, 0.0), (0.2, 4.0)]
    for c in out["cases"]:
        assert set(c) == {"scale_error", "attitude_error_deg", "diverged_fraction_full", "converged_fraction_closed_form"}
        assert 0.0 <= c["diverged_fraction_full"] <= 1.0
    assert set(out["closed_form_initial_error"]) == {"scale_pct_max", "attitude_deg_max"}
    assert png.stat().st_size > 10_000
