"""jumper_train.sim2sim: the shipped stage-0 policy through ControllerCore -> RobotSim, with emulated latency."""
import json
import math
import pathlib
import subprocess
import sys

import numpy as np
import pytest

from jumper_policy.core import ControllerCore
from jumper_sim import robot
from jumper_train.sim2sim import (
    EpisodeOutcome,
    Sim2Sim,
    Sim2SimConfig,
    _CommandLink,
    body_pitch_deg,
    handstand_sample,
    parse_latency_ms,
    summarise,
)

POLICY = "models/policies/stage0/policy.onnx"


@pytest.fixture(scope="module")
def harness(request):
    root = request.config.rootpath
    return Sim2Sim(root / POLICY, Sim2SimConfig(episode_s=3.0))


def _spy_commands(harness, monkeypatch):
    """(episode time, position, kp, kd) of every command RobotSim receives."""
    applied = []
    original = harness.sim.apply_command

    def apply_command(names, q, dq, kp, kd, tau_ff):
        assert tuple(names) == robot.JOINT_NAMES
        applied.append((harness.sim.episode_time_s, np.array(q), np.array(kp), np.array(kd)))
        return original(names, q, dq, kp, kd, tau_ff)

    monkeypatch.setattr(harness.sim, "apply_command", apply_command)
    return applied


def _spy_ticks(monkeypatch):
    """(tick time, position) of every command the controller core computes."""
    computed = []
    original = ControllerCore.tick

    def tick(self, now_s):
        result = original(self, now_s)
        if result.command is not None:
            computed.append((now_s, result.command.position.copy()))
        return result

    monkeypatch.setattr(ControllerCore, "tick", tick)
    return computed


def test_shipped_policy_stands_then_runs_the_policy_which_drives_the_robot(harness, monkeypatch):
    applied = _spy_commands(harness, monkeypatch)
    out = harness.run_episode(seed=0, latency_s=0.0)
    period = harness.contract.control_period_s

    assert out.modes == ("PASSIVE", "STAND", "POLICY")
    stand_s = harness.controller_config.stand_duration_s
    assert stand_s <= out.policy_start_s <= stand_s + 2 * period
    assert out.survived and out.termination == "" and out.end_s == pytest.approx(3.0)
    assert out.time_in_policy_s == pytest.approx(3.0 - out.policy_start_s)
    assert out.commands_sent == out.commands_applied == len(applied) == pytest.approx(3.0 / period, abs=1)

    stand = [a for a in applied if a[0] <= out.policy_start_s]
    policy = [a for a in applied if a[0] > out.policy_start_s + period]
    # STAND: the controller's gains, ending at the default pose, which the robot then holds
    assert np.all(stand[-1][2] == harness.controller_config.stand_kp)
    np.testing.assert_allclose(stand[-1][1], harness.controller_config.robot.default_joint_pos, atol=1e-3)
    # POLICY: the contract's gains and targets far from the STAND pose ...
    assert all(np.all(a[2] == harness.contract.kp) and np.all(a[3] == harness.contract.kd) for a in policy)
    default = np.asarray(harness.controller_config.robot.default_joint_pos)
    assert np.mean([np.abs(a[1] - default).mean() for a in policy]) > 0.3
    # ... which the physics follows: the body pitches nose-down into the handstand, the joints leave the stand pose
    assert out.final_pitch_deg > 30.0
    assert np.abs(harness.sim.sim.joint_pos[0] - default).mean() > 0.2
    # stage 0 is judged on eval.py's window, the last 5 s: here it covers STAND, so no handstand is held
    assert out.hold_ticks == out.commands_sent and out.hold_ok_ticks < out.hold_ticks
    assert out.handstand_held is False and out.success is False


@pytest.mark.parametrize("latency_ms,jitter", [(0.0, 0.0), (6.0, 0.0), (6.0, 0.5)])
def test_each_command_acts_its_latency_after_the_tick_that_computed_it(harness, monkeypatch, latency_ms, jitter):
    monkeypatch.setattr(harness, "config", Sim2SimConfig(episode_s=2.5, jitter=jitter))
    applied = _spy_commands(harness, monkeypatch)
    computed = _spy_ticks(monkeypatch)
    out = harness.run_episode(seed=3, latency_s=latency_ms * 1e-3)
    assert out.modes[-1] == "POLICY" and out.survived

    dt = harness.dt_s
    latency = latency_ms * 1e-3
    # in order, none lost, except those still in flight at the end
    assert 0 <= len(computed) - len(applied) <= math.ceil(latency * (1 + jitter) / harness.contract.control_period_s)
    delays = []
    for (t_applied, q_applied, _, _), (t_tick, q_tick) in zip(applied, computed):
        np.testing.assert_array_equal(q_applied, q_tick)
        delays.append(t_applied - t_tick)
    delays = np.array(delays)
    # a command acts from the first physics step at or after its arrival: delay in [drawn latency, + one step)
    assert delays.min() >= latency * (1 - jitter) - 1e-9
    assert delays.max() < latency * (1 + jitter) + dt + 1e-9
    if jitter > 0.0:
        assert delays.std() > 0.1 * latency  # drawn per command, not one offset
        assert out.mean_latency_s == pytest.approx(latency, rel=0.2)
    else:
        assert np.ptp(delays) < dt + 1e-9


def test_an_episode_is_reproducible_from_its_seed(harness, monkeypatch):
    monkeypatch.setattr(harness, "config", Sim2SimConfig(episode_s=2.3))
    first, again, other = (harness.run_episode(seed, 0.004) for seed in (5, 5, 6))
    assert first == again
    assert other.phase_s != first.phase_s and other.mean_latency_s != first.mean_latency_s


def test_grid_ticks_fall_on_physics_steps_and_act_at_once_at_zero_latency(harness, monkeypatch):
    """--grid-ticks: every tick on a physics step (phase 0); at 0 ms its command acts from that very step."""
    monkeypatch.setattr(harness, "config", Sim2SimConfig(episode_s=0.5, grid_ticks=True))
    computed, applied = _spy_ticks(monkeypatch), _spy_commands(harness, monkeypatch)
    outcome = harness.run_episode(5, 0.0)
    assert outcome.phase_s == 0.0 and computed and len(applied) == len(computed)
    for (tau, q), (t, q_applied, _, _) in zip(computed, applied):
        assert abs(tau / harness.dt_s - round(tau / harness.dt_s)) < 1e-9, "a tick off the physics grid"
        assert t == pytest.approx(tau, abs=1e-9) and np.allclose(q, q_applied)


def test_tick_delays_make_each_tick_late_on_its_own_and_leave_the_other_draws(harness, monkeypatch):
    """--tick-delay-ms: tick n runs at phase + n period + D_n, D_n ~ U[0, delay), each drawn afresh (the deadlines
    stay on the grid, as the ROS loop's do); the phase and the latency draws are those of the same seed without."""
    from jumper_train import sim2sim

    period = harness.contract.control_period_s
    links = []
    original_init = sim2sim._CommandLink.__init__

    def init(self, *args):
        original_init(self, *args)
        links.append(self)

    monkeypatch.setattr(sim2sim._CommandLink, "__init__", init)
    monkeypatch.setattr(harness, "config", Sim2SimConfig(episode_s=1.0))
    plain = harness.run_episode(seed=4, latency_s=0.004)
    monkeypatch.setattr(harness, "config", Sim2SimConfig(episode_s=1.0, tick_delay_s=0.008))
    late_ticks = _spy_ticks(monkeypatch)
    late = harness.run_episode(seed=4, latency_s=0.004)
    n = min(len(links[0].drawn), len(links[1].drawn))
    assert late.phase_s == plain.phase_s and n > 40 and links[0].drawn[:n] == links[1].drawn[:n]
    taus = np.array([tau for tau, _ in late_ticks])
    offsets = taus - late.phase_s - period * np.arange(len(taus))
    assert np.all(offsets >= -1e-9) and np.all(offsets < 0.008)
    assert offsets.std() > 0.001  # drawn per tick, not one offset
    periods = np.diff(taus)
    assert periods.min() < period - 0.002 and periods.max() > period + 0.002
    with pytest.raises(ValueError, match="below the policy's control period"):
        Sim2Sim(harness.policy_path, Sim2SimConfig(tick_delay_s=period))
    with pytest.raises(ValueError, match="tick-delay-ms must be >= 0"):
        Sim2SimConfig(tick_delay_s=-0.001)


def test_command_link_delivers_in_order_whatever_the_draws():
    # latencies U[0, 60 ms] at a 20 ms period: drawn alone, later commands would overtake earlier ones
    link = _CommandLink(latency_s=0.03, jitter=1.0, rng=np.random.default_rng(0))
    for n in range(50):
        link.send(n * 0.02, n)
    arrivals = np.array([a for a, _ in link.queue])
    drawn = np.array([n * 0.02 for n in range(50)]) + np.array(link.drawn)
    assert np.all(np.diff(arrivals) >= 0.0) and np.all(arrivals >= drawn)
    assert np.any(arrivals > drawn + 1e-6)  # some were held back behind a slower predecessor
    assert min(link.drawn) >= 0.0 and max(link.drawn) <= 0.06 and np.ptp(link.drawn) > 0.03
    assert link.arrived(10.0) == list(range(50)) and link.arrived(20.0) == []


def test_command_link_at_zero_latency_delivers_at_once():
    link = _CommandLink(latency_s=0.0, jitter=0.5, rng=np.random.default_rng(0))
    link.send(0.01, "a")
    assert link.arrived(0.009) == [] and link.arrived(0.01) == ["a"] and link.arrived(1.0) == []


def test_pitch_and_handstand_sample():
    down = (math.cos(math.pi / 4), 0.0, math.sin(math.pi / 4), 0.0)  # +90 deg about body y: nose straight down
    assert body_pitch_deg(np.array([1.0, 0.0, 0.0, 0.0])) == pytest.approx(0.0)
    assert body_pitch_deg(np.array(down)) == pytest.approx(90.0)
    air = np.zeros(4, dtype=bool)
    rear_down = air.copy()
    rear_down[robot.leg_index("RL")] = True
    front_down = air.copy()
    front_down[[robot.leg_index("FR"), robot.leg_index("FL")]] = True
    assert handstand_sample(np.array(down), front_down, 45.0)
    assert not handstand_sample(np.array(down), rear_down, 45.0)
    assert not handstand_sample(np.array([1.0, 0.0, 0.0, 0.0]), air, 45.0)


def test_parse_latency_ms():
    assert parse_latency_ms("0, 3,6.5") == (0.0, 3.0, 6.5)
    for bad, match in (("0,x", "'x' is not a number"), ("", "comma-separated"), ("1,,2", "comma-separated"),
                       ("-1", "must be in"), ("nan", "must be in")):
        with pytest.raises(ValueError, match=match):
            parse_latency_ms(bad)


def _outcome(survived, time_in_policy_s, termination="", success=None):
    return EpisodeOutcome(seed=0, latency_s=0.0, phase_s=0.0, modes=("PASSIVE", "STAND", "POLICY"),
                          policy_start_s=2.0, survived=survived, termination=termination, reason="",
                          end_s=2.0 + time_in_policy_s, time_in_policy_s=time_in_policy_s,
                          success=survived if success is None else success, commands_sent=1, commands_applied=1,
                          mean_latency_s=0.0, final_pitch_deg=0.0, hold_ticks=None, hold_ok_ticks=None,
                          handstand_held=None)


def test_summarise_counts_and_takes_the_median_over_falls_only():
    row = summarise(3.0, [_outcome(True, 10.0), _outcome(False, 1.0, "FALL"), _outcome(False, 3.0, "FALL"),
                          _outcome(False, 2.0, "FORBIDDEN_CONTACT"), _outcome(True, 10.0, success=False)])
    assert row.episodes == 5 and row.survived_pct == 40.0 and row.success_pct == 20.0
    assert row.median_fall_s == 2.0 and row.failures == {"FALL": 2, "FORBIDDEN_CONTACT": 1}
    assert summarise(0.0, [_outcome(True, 10.0)]).median_fall_s is None


def _cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "jumper_train.cli", "sim2sim", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=120)


def test_cli_bad_inputs_are_one_line_and_exit_2(repo_root, tmp_path):
    missing = _cli(str(tmp_path / "nope.onnx"), cwd=repo_root)
    bad_list = _cli(POLICY, "--latency-ms", "0,3ms", cwd=repo_root)
    for out, words in ((missing, ("nope.onnx", "not found")), (bad_list, ("--latency-ms", "'3ms'"))):
        assert out.returncode == 2
        lines = out.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("jumper-train sim2sim: error:"), out.stderr
        assert all(w in lines[0] for w in words) and "Traceback" not in out.stderr


def test_cli_prints_the_table_and_writes_json(repo_root, tmp_path):
    path = tmp_path / "s2s.json"
    out = _cli(POLICY, "--episodes", "2", "--latency-ms", "0,4", "--episode-s", "2.5", "--no-progress",
               "--json", str(path), cwd=repo_root)
    assert out.returncode == 0, out.stderr
    assert "| latency ms | episodes | survived | success |" in out.stdout
    assert "| 0 | 2 | 100% | 0% |" in out.stdout and "| 4 | 2 | 100% | 0% |" in out.stdout
    doc = json.loads(path.read_text())
    assert [r["latency_ms"] for r in doc["rows"]] == [0.0, 4.0] and doc["physics_dt_s"] == pytest.approx(0.002)
    assert [e["seed"] for e in doc["episodes"]] == [0, 1, 0, 1]
    assert all(e["modes"] == ["PASSIVE", "STAND", "POLICY"] and e["handstand_held"] is False for e in doc["episodes"])


def test_cli_compares_several_policies_on_the_same_seeds(repo_root, tmp_path):
    import shutil

    other = tmp_path / "other.onnx"
    shutil.copy(POLICY, other)
    out = _cli(POLICY, str(other), "--episodes", "1", "--latency-ms", "0,4", "--episode-s", "2.5", "--no-progress",
               "--json", str(tmp_path / "s2s.json"), cwd=repo_root)
    assert out.returncode == 0, out.stderr
    assert out.stdout.count("| latency ms | episodes |") == 2
    assert "| policy | success @ 0 ms | success @ 4 ms | worst |" in out.stdout
    assert f"| `{other}` | 0% | 0% | 0% |" in out.stdout  # 2.5 s episodes end in STAND's hand-over: no success
    names = sorted(p.name for p in tmp_path.glob("s2s_*.json"))
    assert names == sorted([f"s2s_{pathlib.Path(POLICY).stem}.json", "s2s_other.json"])
    a, b = (json.loads((tmp_path / n).read_text()) for n in names)
    assert [e["end_s"] for e in a["episodes"]] == [e["end_s"] for e in b["episodes"]]  # same file, same seeds


def test_an_episode_that_never_reaches_policy_is_a_failure(harness, monkeypatch):
    monkeypatch.setattr(harness, "config", Sim2SimConfig(episode_s=1.0))  # STAND lasts 2 s
    out = harness.run_episode(seed=0, latency_s=0.0)
    assert out.modes == ("PASSIVE", "STAND") and out.policy_start_s is None and out.time_in_policy_s is None
    assert not out.survived and out.termination == "NO_POLICY" and not out.success


def test_monopedal_success_needs_the_stance_foot_alone_after_the_grace():
    """Stages >= 1: a non-stance foot on the ground after the grace (from entering POLICY) fails the episode."""
    from types import SimpleNamespace

    from jumper_policy.core import TickResult
    from jumper_policy.modes import Mode
    from jumper_sim.physics import Termination
    from jumper_train.sim2sim import _EpisodeTracker

    fl = robot.leg_index("FL")
    running = SimpleNamespace(done=False, termination=Termination.NONE, reason="")
    link = _CommandLink(0.0, 0.0, np.random.default_rng(0))

    def run(touching_legs_after_grace):
        tracker = _EpisodeTracker(None, 4.0, Mode.PASSIVE, monopedal=(fl, 1.0))
        quat = np.array([1.0, 0.0, 0.0, 0.0])
        for k in range(200):  # POLICY from 0 s, 20 ms ticks, grace 1 s
            touched = np.zeros(4, dtype=bool)
            touched[fl] = True
            touched[[robot.leg_index(leg) for leg in ("FR", "RR")]] = True  # during the grace: allowed
            if k * 0.02 > 1.0:
                touched[:] = False
                touched[fl] = True
                touched[[robot.leg_index(leg) for leg in touching_legs_after_grace]] = True
            tracker.on_tick(k * 0.02, TickResult(command=None, mode=Mode.POLICY, compute_s=0.0), quat, touched)
        return tracker.outcome(0, 0.0, 0.0, running, 4.0, link, 0, 0.0, "velocity")

    alone = run(())
    assert alone.survived and alone.success and alone.mono_violation_ticks == 0 and alone.mono_ticks > 100
    tapped = run(("FR",))
    assert tapped.survived and not tapped.success and tapped.mono_violation_ticks == tapped.mono_ticks


def test_stage2_policy_hops_through_the_controllers_command_limits(request):
    """The stage-2 policy presses joints against their stops (targets past the range, as in the trainer's PD).
    With the supervisor clamping targets at the range itself, it fell 1.3-3.5 s into POLICY in every start on
    flat ground; with the motor-reach widening (Supervisor.limit_command) it hops on."""
    root = request.config.rootpath
    policy = root / "models/policies/stage2/policy.onnx"
    s2s = Sim2Sim(policy, Sim2SimConfig(episode_s=7.0, terrain="T4_slope", level=0, cmd_vel=(0.3, 0.0, 0.0)))
    out = s2s.run_episode(seed=0, latency_s=0.003)
    assert out.modes == ("PASSIVE", "STAND", "POLICY")
    assert out.survived and out.termination == "", out.reason
    assert out.time_in_policy_s > 4.5
    # ... and, with the heading held (its contract's heading_control), along its course: 0.3 m/s for ~5 s
    assert s2s.contract.heading_control is not None
    assert out.progress_m > 1.0, out.progress_m


def test_sim2real_switches_on_the_simulators_noise_latency_and_randomisation(request):
    from jumper_train.sim2sim import LatencyRow, table

    root = request.config.rootpath
    plain = Sim2Sim(root / POLICY, Sim2SimConfig(episode_s=3.0))
    harsh = Sim2Sim(root / POLICY, Sim2SimConfig(episode_s=3.0, sim2real=True))
    assert not plain.node_config.sim.sim2real.enabled and harsh.node_config.sim.sim2real.enabled
    row = LatencyRow(0.0, 1, 100.0, 100.0, None, {})
    assert "no sensor noise" in table(plain, [row], 0) and "sim2real on" in table(harsh, [row], 0)
    # the randomisation reaches the physics: another base mass in every episode, the nominal one without
    masses = set()
    for seed in range(3):
        harsh.sim.reset("plane", 0, seed)
        masses.add(round(float(harsh.sim.sim.model_field("body_mass")[0, 1]), 6))
    assert len(masses) == 3
    plain.sim.reset("plane", 0, 0)
    assert float(plain.sim.sim.model_field("body_mass")[0, 1]) == pytest.approx(float(plain.sim.sim.model.body_mass[1]))


def test_the_table_of_a_goal_policy_counts_the_goal_reached(request):
    from jumper_train.sim2sim import LatencyRow, table

    root = request.config.rootpath
    goal = Sim2Sim(root / "models/policies/stage3/policy.onnx",
                   Sim2SimConfig(episode_s=3.0, terrain="T5_gap", level=0))
    assert goal.contract.command_type == "goal"
    text = table(goal, [LatencyRow(0.0, 1, 100.0, 100.0, None, {})], 0)
    assert "the goal region reached" in text and "stance foot alone" not in text
    held = Sim2Sim(root / "models/policies/stage3/policy.onnx",
                   Sim2SimConfig(episode_s=3.0, terrain="T5_gap", level=0, goal_hold_s=4.5))
    assert held.node_config.sim.termination.goal_hold_s == 4.5  # --goal-hold-s over config/sim.yaml's
    assert "the goal region reached within the episode and held 4.5 s" in table(
        held, [LatencyRow(0.0, 1, 100.0, 100.0, None, {})], 0)
    with pytest.raises(ValueError, match="--goal-hold-s"):
        Sim2SimConfig(goal_hold_s=-1.0)


def test_sim2sim_judges_by_the_contact_rule_in_the_contract(request, tmp_path):
    import dataclasses

    import onnx

    from jumper_policy.contract import read_from_onnx, write_to_onnx

    source = request.config.rootpath / "models/policies/stage3/policy.onnx"
    rules = {}
    for may_touch in (False, True):
        path = tmp_path / f"stance_leg_may_touch_{may_touch}.onnx"
        model = onnx.load(str(source))
        write_to_onnx(model, dataclasses.replace(read_from_onnx(source), stance_leg_may_touch=may_touch))
        onnx.save(model, str(path))
        s2s = Sim2Sim(path, Sim2SimConfig(episode_s=3.0, terrain="T5_gap", level=0))
        rules[may_touch] = s2s.node_config.sim.termination.stance_leg_may_touch
    assert rules == {False: False, True: True}


def test_sim2sim_counts_a_goal_by_the_hold_in_the_contract_unless_told(request, tmp_path):
    import dataclasses

    import onnx

    from jumper_policy.contract import read_from_onnx, write_to_onnx

    source = request.config.rootpath / "models/policies/stage3/policy.onnx"
    path = tmp_path / "held.onnx"
    model = onnx.load(str(source))
    write_to_onnx(model, dataclasses.replace(read_from_onnx(source), goal_hold_s=5.0))
    onnx.save(model, str(path))
    holds = [Sim2Sim(path, Sim2SimConfig(episode_s=3.0, terrain="T5_gap", level=0, goal_hold_s=flag))
             .node_config.sim.termination.goal_hold_s for flag in (None, 1.5, 0.0)]
    assert holds == [5.0, 1.5, 0.0]
