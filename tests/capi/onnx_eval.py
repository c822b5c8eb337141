#!/usr/bin/python3
"""Evaluates an ONNX model from `hsac export --format onnx` with numpy (onnx 1.12 has the checker but
no reference runtime), op by op in float32, and compares its outputs with the C API's deterministic
actions written by act_dump.

Usage: onnx_eval.py MODEL OBS.f32 N OBS_SIZE ACTS_DIR
  OBS.f32: N x OBS_SIZE float32 observations; ACTS_DIR holds discrete.i32, continuous.f32 and
  normalized.f32 (absent parts are absent files). Prints the largest differences; exits 1 on any
  discrete mismatch or a continuous difference above 1e-5 (normalized units, and relative to the
  bounds' range for environment units).
"""
import os
import sys

import numpy as np
import onnx
from onnx import numpy_helper


def attrs(node):
    return {a.name: onnx.helper.get_attribute_value(a) for a in node.attribute}


def run(model, obs):
    env = {i.name: numpy_helper.to_array(i) for i in model.graph.initializer}
    env["obs"] = obs
    for n in model.graph.node:
        a = attrs(n)
        x = [env[i] for i in n.input]
        op = n.op_type
        if op == "Gemm":
            assert a.get("transB", 0) == 1 and a.get("transA", 0) == 0
            y = x[0] @ x[1].T + x[2]
        elif op == "Relu":
            y = np.maximum(x[0], np.float32(0))
        elif op == "LeakyRelu":
            y = np.where(x[0] > 0, x[0], x[0] * np.float32(a["alpha"]))
        elif op == "Tanh":
            y = np.tanh(x[0])
        elif op == "Atanh":
            y = np.arctanh(x[0])
        elif op == "Slice":
            s, e, ax = int(x[1][0]), int(x[2][0]), int(x[3][0])
            assert ax == 1
            y = x[0][:, s:e]
        elif op == "Softmax":
            assert a["axis"] == 1
            m = x[0] - x[0].max(axis=1, keepdims=True)
            ex = np.exp(m)
            y = ex / ex.sum(axis=1, keepdims=True)
        elif op == "ArgMax":
            assert a["axis"] == 1 and a.get("keepdims", 1) == 1 and a.get("select_last_index", 0) == 0
            y = np.argmax(x[0], axis=1).astype(np.int64)[:, None]  # the first maximum
        elif op == "Concat":
            y = np.concatenate(x, axis=a["axis"])
        elif op == "Clip":
            y = np.clip(x[0], x[1], x[2])
        elif op == "ReduceSum":
            y = x[0].sum(axis=tuple(int(v) for v in x[1]), keepdims=bool(a.get("keepdims", 1)))
        elif op in ("Add", "Sub", "Mul", "Div", "Min", "Max"):
            f = {"Add": np.add, "Sub": np.subtract, "Mul": np.multiply, "Div": np.divide,
                 "Min": np.minimum, "Max": np.maximum}[op]
            y = f(x[0], x[1])
        elif op == "Sqrt":
            y = np.sqrt(x[0])
        elif op == "Reciprocal":
            y = np.float32(1) / x[0]
        else:
            raise SystemExit(f"onnx_eval: op {op} is not implemented here")
        if y.dtype == np.float64:
            y = y.astype(np.float32)
        env[n.output[0]] = y
    return {o.name: env[o.name] for o in model.graph.output}


def main():
    path, obs_path, n, od, acts = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4]), sys.argv[5]
    model = onnx.load(path)
    onnx.checker.check_model(model)
    obs = np.fromfile(obs_path, dtype=np.float32).reshape(n, od)
    out = run(model, obs)
    ok = True
    # every part the C API wrote must be in the graph, and nothing else
    for part, f in (("discrete", "discrete.i32"), ("continuous", "continuous.f32"), ("normalized", "normalized.f32")):
        if os.path.exists(os.path.join(acts, f)) != (part in out):
            print(f"the graph's outputs {sorted(out)} do not match the C API's parts ({part})")
            ok = False
    if "discrete" in out:
        want = np.fromfile(os.path.join(acts, "discrete.i32"), dtype=np.int32).reshape(out["discrete"].shape)
        bad = int((want != out["discrete"]).sum())
        print(f"discrete: {bad} of {want.size} choices differ")
        ok &= bad == 0
    if "continuous" in out:
        init = {i.name: numpy_helper.to_array(i) for i in model.graph.initializer}
        lo = next(v for k, v in init.items() if k.startswith("low"))
        hi = next(v for k, v in init.items() if k.startswith("high"))
        for name, scale in (("normalized", 1.0), ("continuous", hi - lo)):
            want = np.fromfile(os.path.join(acts, name + ".f32"), dtype=np.float32).reshape(out[name].shape)
            d = float(np.max(np.abs(want.astype(np.float64) - out[name]) / scale))
            print(f"{name}: max difference {d:.3g}" + (" (relative to the bounds' range)" if name == "continuous" else ""))
            ok &= d <= 1e-5
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
