"""`jumper-train card` ships a run: a verified ONNX, the resumable checkpoint, curves and a card built from the run."""

import json
import pathlib

from jumper_policy.contract import read_from_onnx


def test_card_is_built_from_the_run_and_its_eval(tmp_path, stage0_policy):
    from jumper_train.card import make_card
    from jumper_train.eval import evaluate, write_report

    run = pathlib.Path(stage0_policy).parent
    json_path, _ = write_report(evaluate(stage0_policy, episodes=2), tmp_path / "eval")
    out = tmp_path / "models" / "stage0"
    md = make_card(run, out, [json_path], "jumper-train stage 0 --out run", notes="tried: nothing yet")

    card = json.loads((out / "card.json").read_text())
    assert card["stage"] == 0 and card["iterations"] == 1 and card["env_steps"] > 0
    assert card["command"] == "jumper-train stage 0 --out run" and card["notes"] == "tried: nothing yet"
    assert card["evaluation"][0]["episodes"] == 2 and "per_episode" not in card["evaluation"][0]
    assert read_from_onnx(out / "policy.onnx").stage == 0  # exported (and parity-checked) from the copy
    assert (out / "checkpoint.pt").stat().st_size > 0 and (out / "training_curves.png").stat().st_size > 0
    text = md.read_text()
    assert "| 0 | flat |" in text and card["id"] in text and "--resume" in card["resume"]


def test_an_in_training_card_keeps_the_controller_on_the_shipped_stages(tmp_path, stage0_policy):
    import pytest

    from jumper_policy.core import find_default_policy
    from jumper_train.card import make_card

    run = pathlib.Path(stage0_policy).parent
    models = tmp_path / "models"
    shipped = models / "stage0"
    make_card(run, shipped, [], "jumper-train stage 0 --out run")
    training = models / "stage1"
    md = make_card(run, training, [], "jumper-train stage 1 --out run", in_training=True)
    card = json.loads((training / "card.json").read_text())
    assert card["status"] == "in training (not shipped)" and card["files"]["policy"] == "policy_in_training.onnx"
    assert (training / "policy_in_training.onnx").exists() and not (training / "policy.onnx").exists()
    assert "IN TRAINING" in md.read_text()
    assert find_default_policy([models]) == shipped / "policy.onnx"  # the controller's default is unchanged
    with pytest.raises(ValueError, match="shipped"):
        make_card(run, shipped, [], "x", in_training=True)  # never next to a shipped policy
    make_card(run, training, [], "jumper-train stage 1 --out run")  # shipping it later replaces the in-training ONNX
    assert (training / "policy.onnx").exists() and not (training / "policy_in_training.onnx").exists()


def test_a_baseline_card_says_baseline_and_stays_out_of_the_policies(tmp_path, stage0_policy):
    import pytest

    from jumper_train.cli import main

    run = pathlib.Path(stage0_policy).parent
    out = tmp_path / "models" / "baselines" / "stage0_scratch"
    assert main(["card", str(run), "--command", "jumper-train stage 0 --baseline scratch", "--out", str(out),
                 "--baseline"]) == 0
    card = json.loads((out / "card.json").read_text())
    assert card["status"].startswith("baseline") and card["files"]["policy"] == "policy.onnx"
    assert "BASELINE, not shipped" in (out / "card.md").read_text()
    with pytest.raises(SystemExit, match="shipped policies"):
        main(["card", str(run), "--command", "x", "--out", str(tmp_path / "models" / "policies" / "stage0"),
              "--baseline"])
    with pytest.raises(SystemExit, match="pick one"):
        main(["card", str(run), "--command", "x", "--out", str(out), "--baseline", "--in-training"])
