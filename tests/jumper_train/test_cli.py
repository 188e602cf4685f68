import subprocess
import sys


def run(*args, cwd):
    return subprocess.run([sys.executable, "-m", "jumper_train.cli", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=120)


def test_help_lists_the_commands_and_baselines(repo_root):
    out = run("stage", "--help", cwd=repo_root)
    assert out.returncode == 0
    for word in ("--guide", "--resume", "--envs", "--iterations", "--seed", "--out", "scratch", "dense-pretrained"):
        assert word in out.stdout


def test_missing_config_is_a_clear_error(repo_root, tmp_path):
    out = run("stage", "0", "--config", str(tmp_path / "nope.yaml"), "--out", str(tmp_path / "run"), cwd=repo_root)
    assert out.returncode == 2
    assert "nope.yaml" in out.stderr and "not found" in out.stderr


def test_wrong_stage_config_is_refused(repo_root, tmp_path):
    out = run("stage", "1", "--config", str(repo_root / "config/train/stage0.yaml"), "--out", str(tmp_path / "r"),
              cwd=repo_root)
    assert out.returncode != 0 and "stage-0 config" in out.stderr
