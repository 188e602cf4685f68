"""jumper_msgs builds and its interfaces cross real DDS between two processes unchanged.

A publisher process and a subscriber process (real rclpy, FastDDS, a domain id of this test's own) exchange every
message type with non-default values in every field; a service server process and a client process exchange
ResetSim and SetMode. The received values are compared field by field with what was sent.
"""

from __future__ import annotations

import importlib.util
import json
import os
import pathlib
import subprocess
import sys

import pytest

PEER = pathlib.Path(__file__).with_name("peer.py")
# Discovery takes 0-0.5 s when both sides start together, a late joiner up to ~3 s; process start-up with rclpy
# another second or two on a busy machine. Generous limits: a pass is usually a few seconds.
EXCHANGE_S = 40.0


def _load_peer():
    spec = importlib.util.spec_from_file_location("jumper_msgs_roundtrip_peer", PEER)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


peer = _load_peer()


def _start(role: str, seconds: float) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, str(PEER), role, str(seconds)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=os.environ.copy())


def _stop(process: subprocess.Popen) -> None:
    if process.poll() is None:
        process.terminate()
        try:
            process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()


def _exchange(server_role: str, client_role: str) -> dict:
    """Run a long-lived `server_role` peer and a `client_role` peer; return the client's JSON output."""
    server = _start(server_role, EXCHANGE_S + 15)
    client = _start(client_role, EXCHANGE_S)
    try:
        out, err = client.communicate(timeout=EXCHANGE_S + 20)
    finally:
        _stop(client)
        _stop(server)
    assert client.returncode == 0, f"{client_role} peer failed (rc {client.returncode}): {err.strip()}"
    return json.loads(out)


def _assert_same(received, sent, path: str) -> None:
    """Compare recursively, naming the first field that differs."""
    if isinstance(sent, dict):
        assert isinstance(received, dict), f"{path}: expected a message, got {received!r}"
        assert set(received) == set(sent), f"{path}: fields {sorted(received)} != {sorted(sent)}"
        for name in sent:
            _assert_same(received[name], sent[name], f"{path}.{name}")
    elif isinstance(sent, list):
        assert isinstance(received, list) and len(received) == len(sent), \
            f"{path}: {len(received) if isinstance(received, list) else received!r} items, sent {len(sent)}"
        for index, (got, want) in enumerate(zip(received, sent)):
            _assert_same(got, want, f"{path}[{index}]")
    else:
        assert received == sent, f"{path}: received {received!r}, sent {sent!r}"


def test_constants_are_defined():
    from jumper_msgs.msg import ControllerStatus, EpisodeStatus, HeightMap

    assert (HeightMap.REGION_BODY, HeightMap.REGION_FOOT) == (0, 1)
    modes = [ControllerStatus.MODE_PASSIVE, ControllerStatus.MODE_STAND, ControllerStatus.MODE_POLICY,
             ControllerStatus.MODE_DAMPING]
    assert modes == [0, 1, 2, 3]
    terminations = [EpisodeStatus.TERMINATION_NONE, EpisodeStatus.TERMINATION_FALL,
                    EpisodeStatus.TERMINATION_FORBIDDEN_CONTACT, EpisodeStatus.TERMINATION_OUT_OF_BOUNDS,
                    EpisodeStatus.TERMINATION_GOAL_REACHED, EpisodeStatus.TERMINATION_TIME_OUT]
    assert terminations == [0, 1, 2, 3, 4, 5]


def test_samples_set_every_field_to_a_non_default_value():
    """The round trip only proves something for fields whose sent value differs from the default."""
    for name, msg in peer.sample_messages().items():
        default = peer.to_plain(type(msg)())
        sent = peer.to_plain(msg)
        for field in sent:
            if field == "header":
                continue
            assert sent[field] != default[field], f"{name}.{field} is sent with its default value"


def test_messages_round_trip_between_processes(ros_domain_id):
    received = _exchange("publish", "subscribe")
    for name, msg in peer.sample_messages().items():
        assert name in received, f"{name} was not received"
        _assert_same(received[name], peer.to_plain(msg), name)


def test_services_round_trip_between_processes(ros_domain_id):
    responses = _exchange("serve", "call")
    requests = peer.sample_requests()
    for key, request in requests.items():
        if key == "reset":
            from jumper_msgs.srv import ResetSim

            expected = peer.answer_reset(request, ResetSim.Response())
        else:
            from jumper_msgs.srv import SetMode

            expected = peer.answer_mode(request, SetMode.Response())
        _assert_same(responses[key], peer.to_plain(expected), key)
    assert responses["reset"]["message"] == "gap|9|4242|-1.5,0.25,0.3|0.0,0.0,0.5,0.5"
    assert responses["mode_known"]["success"] is True
    assert responses["mode_unknown"]["success"] is False
