"""Load an exported policy (ONNX `obs` -> `actions`, contract in its metadata) and run it on one thread.

One thread for intra- and inter-op: the controller shares two cores with the simulator, and for a small MLP the
thread pool's wake-up costs more than it saves.
"""

from __future__ import annotations

import pathlib
from typing import Any, Mapping

import numpy as np

from jumper_policy.contract import ContractError, PolicyContract, contract_from_metadata, validate

INPUT_NAME = "obs"
OUTPUT_NAME = "actions"


class PolicyLoadError(RuntimeError):
    """A policy file that cannot be used: missing, corrupt, wrong interface or a contract that disagrees."""

    def __init__(self, path: str | pathlib.Path, problems: list[str]) -> None:
        self.path = str(path)
        self.problems = list(problems)
        super().__init__(f"policy {self.path} refused: " + "; ".join(self.problems))


def _static_dim(shape: list[Any], index: int) -> int | None:
    if len(shape) <= index or not isinstance(shape[index], int):
        return None
    return shape[index]


class OnnxPolicy:
    """A loaded, contract-checked policy. `act(obs (N, D) float32) -> (N, J) float32`."""

    def __init__(self, path: str | pathlib.Path, expected: Mapping[str, Any] | None = None) -> None:
        import onnxruntime as ort  # here, so importing this module stays cheap for tools that only read contracts

        self.path = pathlib.Path(path)
        if not self.path.is_file():
            raise PolicyLoadError(self.path, ["file does not exist"])
        options = ort.SessionOptions()
        options.intra_op_num_threads = 1
        options.inter_op_num_threads = 1
        options.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
        options.log_severity_level = 3  # warnings about unused initialisers are noise on every start
        try:
            self._session = ort.InferenceSession(str(self.path), options, providers=["CPUExecutionProvider"])
        except Exception as exc:  # onnxruntime raises several unrelated types for unreadable files
            raise PolicyLoadError(self.path, [f"not a loadable ONNX model ({type(exc).__name__}: {exc})"]) from exc

        meta = self._session.get_modelmeta().custom_metadata_map
        try:
            self.contract: PolicyContract = contract_from_metadata(meta, str(self.path))
        except ContractError as exc:
            raise PolicyLoadError(self.path, [str(exc)]) from exc

        problems = []
        inputs = {i.name: i for i in self._session.get_inputs()}
        outputs = {o.name: o for o in self._session.get_outputs()}
        if list(inputs) != [INPUT_NAME]:
            problems.append(f"inputs are {list(inputs)}, expected exactly ['{INPUT_NAME}']")
        if OUTPUT_NAME not in outputs:
            problems.append(f"outputs are {list(outputs)}, expected '{OUTPUT_NAME}'")
        expected_full = dict(expected or {})
        if INPUT_NAME in inputs:
            if inputs[INPUT_NAME].type != "tensor(float)":
                problems.append(f"input '{INPUT_NAME}' is {inputs[INPUT_NAME].type}, expected tensor(float)")
            obs_dim = _static_dim(inputs[INPUT_NAME].shape, 1)
            if obs_dim is None:
                problems.append(f"input '{INPUT_NAME}' shape {inputs[INPUT_NAME].shape} has no fixed width")
            else:
                expected_full.setdefault("obs_dim", obs_dim)
        if OUTPUT_NAME in outputs:
            act_dim = _static_dim(outputs[OUTPUT_NAME].shape, 1)
            if act_dim is not None and act_dim != self.contract.n_joints:
                problems.append(f"output '{OUTPUT_NAME}' has width {act_dim}, the contract has {self.contract.n_joints} joints")
        problems.extend(validate(self.contract, expected_full))
        if problems:
            raise PolicyLoadError(self.path, problems)
        self.obs_dim = self.contract.obs_dim
        self.n_joints = self.contract.n_joints
        # The controller's per-tick path: fixed (1, D) -> (1, J) buffers bound once, so a tick skips the
        # per-call input/output marshalling of session.run (about 5 us of ~22 here).
        self.obs_buffer = np.zeros((1, self.obs_dim), dtype=np.float32)
        self._action_buffer = np.zeros((1, self.n_joints), dtype=np.float32)
        self._binding = self._session.io_binding()
        self._binding.bind_ortvalue_input(INPUT_NAME, ort.OrtValue.ortvalue_from_numpy(self.obs_buffer))
        self._binding.bind_ortvalue_output(OUTPUT_NAME, ort.OrtValue.ortvalue_from_numpy(self._action_buffer))
        # onnxruntime allocates and plans on the first run: do it now, not in the first POLICY tick
        self._session.run_with_iobinding(self._binding)

    def act(self, obs: np.ndarray) -> np.ndarray:
        obs = np.ascontiguousarray(obs, dtype=np.float32)
        if obs.ndim != 2 or obs.shape[1] != self.obs_dim:
            raise ValueError(f"observation has shape {obs.shape}, policy takes (N, {self.obs_dim})")
        return self._session.run([OUTPUT_NAME], {INPUT_NAME: obs})[0]

    def act_buffered(self) -> np.ndarray:
        """Run on whatever was written into obs_buffer (1, D); returns a copy of the (J,) action."""
        self._session.run_with_iobinding(self._binding)
        return self._action_buffer[0].copy()


def load_policy(path: str | pathlib.Path, expected: Mapping[str, Any] | None = None) -> OnnxPolicy:
    return OnnxPolicy(path, expected)
