"""``vinkit observability``: catalog names, YAML files, --check, --json, --latex, --list, errors."""

from __future__ import annotations

import json

from vinkit.cli.main import main


def test_json_keys_and_checks(capsys):
    assert main(["observability", "icra2011", "--check", "r_x^2 + r_y^2 + r_z^2", "--check", "q_z",
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("state_dim", "rank", "observable", "symmetries", "checks", "seconds"):
        assert key in out
    assert out["state_dim"] == 10 and out["rank"] == 9 and out["observable"] is False
    assert len(out["symmetries"]) == 1 and len(out["symmetries"][0]) == 10
    assert out["checks"]["r_x^2 + r_y^2 + r_z^2"] is True and out["checks"]["q_z"] is False


def test_yaml_file_and_latex(tmp_path, capsys):
    path = tmp_path / "uni.yaml"
    path.write_text('state: [x, y, theta]\ninputs: {known: [v, omega]}\n'
                    'dynamics: {x: "v*cos(theta)", y: "v*sin(theta)", theta: omega}\noutputs: ["x^2 + y^2"]\n')
    assert main(["observability", str(path), "--latex"]) == 0
    text = capsys.readouterr().out
    assert "rank 2 / 3" in text and r"\mathbf{w}_1" in text


def test_list(capsys):
    assert main(["observability", "--list", "--json"]) == 0
    names = {e["name"] for e in json.loads(capsys.readouterr().out)}
    assert {"unicycle-gps", "unicycle-gps-unknown-v", "icra2011"} | {f"fnt-thm{k}" for k in range(1, 6)} <= names


def test_errors_exit_2(capsys):
    assert main(["observability", "no-such-system"]) == 2
    assert "unknown catalog system 'no-such-system'" in capsys.readouterr().err
    assert main(["observability", "unicycle-gps", "--check", "z + 1"]) == 2
    assert "--check 'z + 1': unknown symbol(s) z" in capsys.readouterr().err
    assert main(["observability"]) == 2
