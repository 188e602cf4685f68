import json

import pytest


def test_eval_writes_paper_metrics_in_range(tmp_path, stage0_policy):
    from jumper_train.eval import evaluate, write_report

    result = evaluate(stage0_policy, terrain="flat", level=0, episodes=3)
    assert result["episodes"] == 3 and result["stage"] == 0
    for key in ("R_rear", "R_front", "P_base", "T_vel"):
        assert 0.0 <= result["metrics"][key]["mean"] <= 1.0, key
    assert result["metrics"]["P_mono"] is None and result["metrics"]["T_reach"] is None  # not applied at stage 0
    assert 0.0 <= result["success_pct"]["mean"] <= 100.0
    json_path, md_path = write_report(result, tmp_path)
    assert json.loads(json_path.read_text())["level"] == 0
    assert "| 0 | flat |" in md_path.read_text()


def test_eval_refuses_a_policy_of_another_stage_config(repo_root, stage0_policy):
    from jumper_train.eval import evaluate

    with pytest.raises(ValueError, match="does not match"):
        evaluate(stage0_policy, episodes=1, config=repo_root / "config/train/stage2.yaml")
