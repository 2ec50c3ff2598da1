"""Small hand-built ONNX policies for the leaderboard tests: valid ones (distinct files that act
alike), one whose forward pass never ends, one that asks for more memory than any limit."""
from pathlib import Path

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper


def _model(nodes, inits, tag: str, graphs_extra=()) -> onnx.ModelProto:
    obs = helper.make_tensor_value_info("obs", TensorProto.UINT8, ["N", 6, 84, 84])
    action = helper.make_tensor_value_info("action", TensorProto.INT64, ["N"])
    graph = helper.make_graph(nodes, "policy", [obs], [action], initializer=inits)
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 18)], doc_string=tag)
    model.ir_version = 9
    onnx.checker.check_model(model, full_check=True)
    return model


def _reduce_to_batch(extra_into: str | None = None) -> tuple[list, list]:
    """obs -> (N,) float zeros (plus ``extra_into`` times zero, to keep a node alive)."""
    inits = [numpy_helper.from_array(np.array([1, 2, 3], np.int64), "axes"),
             numpy_helper.from_array(np.array(0.0, np.float32), "zero")]
    nodes = [helper.make_node("Cast", ["obs"], ["f"], to=TensorProto.FLOAT),
             helper.make_node("ReduceMean", ["f", "axes"], ["m"], keepdims=0),
             helper.make_node("Mul", ["m", "zero"], ["z"])]
    if extra_into:
        nodes += [helper.make_node("Mul", [extra_into, "zero"], ["ez"]),
                  helper.make_node("Add", ["z", "ez"], ["z2"])]
    return nodes, inits


def constant_policy(path: Path, action: int = 0, tag: str = "") -> Path:
    """A valid discrete policy that always takes ``action``; ``tag`` makes the file distinct."""
    nodes, inits = _reduce_to_batch()
    inits.append(numpy_helper.from_array(np.array(float(action), np.float32), "a"))
    nodes += [helper.make_node("Add", ["z", "a"], ["fa"]),
              helper.make_node("Cast", ["fa"], ["action"], to=TensorProto.INT64)]
    onnx.save(_model(nodes, inits, f"constant {action} {tag}"), str(path))
    return path


def endless_policy(path: Path) -> Path:
    """A valid model whose forward pass loops (practically) forever."""
    body = helper.make_graph(
        [helper.make_node("Identity", ["cond_in"], ["cond_out"]),
         helper.make_node("Add", ["v_in", "one_b"], ["v_out"])],
        "body",
        [helper.make_tensor_value_info("i", TensorProto.INT64, []),
         helper.make_tensor_value_info("cond_in", TensorProto.BOOL, []),
         helper.make_tensor_value_info("v_in", TensorProto.FLOAT, [])],
        [helper.make_tensor_value_info("cond_out", TensorProto.BOOL, []),
         helper.make_tensor_value_info("v_out", TensorProto.FLOAT, [])],
        initializer=[numpy_helper.from_array(np.array(1.0, np.float32), "one_b")])
    nodes, inits = _reduce_to_batch(extra_into="v_final")
    inits += [numpy_helper.from_array(np.array(2**62, np.int64), "trips"),
              numpy_helper.from_array(np.array(True), "cond"),
              numpy_helper.from_array(np.array(0.0, np.float32), "v0")]
    nodes.insert(0, helper.make_node("Loop", ["trips", "cond", "v0"], ["v_final"], body=body))
    nodes.append(helper.make_node("Cast", ["z2"], ["action"], to=TensorProto.INT64))
    onnx.save(_model(nodes, inits, "endless"), str(path))
    return path


def memory_hog_policy(path: Path, gib: int = 64) -> Path:
    """A valid model that fills a tensor of ``gib`` GiB on every forward pass."""
    nodes, inits = _reduce_to_batch(extra_into="s")
    inits.append(numpy_helper.from_array(np.array([gib * 2**28], np.int64), "shape"))
    nodes = [helper.make_node("ConstantOfShape", ["shape"], ["big"],
                              value=helper.make_tensor("v", TensorProto.FLOAT, [1], [1.0])),
             helper.make_node("ReduceSum", ["big"], ["s"], keepdims=0)] + nodes
    nodes.append(helper.make_node("Cast", ["z2"], ["action"], to=TensorProto.INT64))
    onnx.save(_model(nodes, inits, "memory hog"), str(path))
    return path


def brightness_policy(path: Path) -> Path:
    """A valid discrete policy whose action is the observation's mean brightness in six bands
    (0-42 -> 0, ..., 213-255 -> 5): one that acts on what it sees."""
    nodes, inits = _reduce_to_batch()
    inits.append(numpy_helper.from_array(np.array(6.0 / 256.0, np.float32), "bands"))
    nodes += [helper.make_node("Mul", ["m", "bands"], ["b"]), helper.make_node("Floor", ["b"], ["fb"]),
              helper.make_node("Cast", ["fb"], ["action"], to=TensorProto.INT64)]
    onnx.save(_model(nodes, inits, "brightness"), str(path))
    return path
