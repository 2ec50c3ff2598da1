"""``scanrl export``: a trained policy as an ONNX file (observation in, action out), checked
against the torch policy by running onnxruntime on the same inputs."""
from __future__ import annotations

import dataclasses
import logging
import warnings
from pathlib import Path

import numpy as np
import torch
from torch import nn

from groundwork.atomic import atomic_path
from scanrl.agents import registry
from scanrl.agents.policy_file import OnnxPolicy, PolicyFileError, SB3Policy


def torch_head(model, algo: str | None = None) -> tuple[nn.Module, list[str]]:
    """The greedy policy of ``model`` as a torch module, and its output names: the head its
    algorithm registers (``algo``, or the algorithm of the model's class)."""
    found = registry.get(algo) if algo else registry.of_model(model)
    return found.module().onnx_head(model)


def export_onnx(policy_zip: str | Path, onnx_path: str | Path, check_batch: int = 8, seed: int = 0,
                card: bool = False, env_config: str | Path | None = None) -> float:
    """Export a ``scanrl train`` policy to ``onnx_path``; returns the largest absolute difference
    between onnxruntime's and torch's outputs on ``check_batch`` random observations. Raises
    :class:`~scanrl.agents.policy_file.PolicyFileError` if the export does not match. With
    ``card``, the policy's card is written beside it (:mod:`scanrl.agents.policy_card`): the
    env and the training run from ``env_config`` (a training config, TOML) if given, else from
    the run directory's ``config.toml``. Nothing is written unless all of it succeeds: a card
    that cannot be made is refused before the ONNX is exported."""
    # onnx: loaded only where a policy file is exported or checked
    import onnx

    # the exporter warns once per torchvision operator it could register; policies use none
    logging.getLogger("torch.onnx._internal.exporter._registration").setLevel(logging.ERROR)

    src = SB3Policy(policy_zip)
    card_source = _card_source(policy_zip, env_config) if card else None
    head, outputs = torch_head(src.model, src.algo)
    c, h, w = src.spec.obs_shape
    example = torch.zeros(2, c, h, w, dtype=torch.uint8)
    onnx_path = Path(onnx_path)
    with atomic_path(onnx_path) as tmp:
        batch = torch.export.Dim("batch", min=1, max=4096)
        with warnings.catch_warnings():   # torch's own deprecation inside the exporter, not ours
            warnings.filterwarnings("ignore", message=".*LeafSpec.*", category=FutureWarning)
            prog = torch.onnx.export(head, (example,), dynamo=True, input_names=["obs"], output_names=outputs,
                                     dynamic_shapes=({0: batch},), external_data=False, verbose=False, report=False)
        prog.save(str(tmp))
        onnx.checker.check_model(str(tmp), full_check=True)
        # compare before the file is published
        rng = np.random.Generator(np.random.PCG64(seed))
        obs = rng.integers(0, 256, size=(check_batch, c, h, w), dtype=np.uint8)
        with torch.no_grad():
            ref = head(torch.from_numpy(obs))
        ref = [r.numpy() for r in (ref if isinstance(ref, tuple) else (ref,))]
        sess = OnnxPolicy(tmp).session
        got = sess.run(outputs, {"obs": obs})
        diff = 0.0
        for name, r, g in zip(outputs, ref, got, strict=False):
            if name == "action" and r.dtype.kind == "i":
                if not np.array_equal(r, g):
                    raise PolicyFileError(onnx_path, "exported greedy actions differ from torch's")
            else:
                diff = max(diff, float(np.max(np.abs(r - g))))
        scale = max(1.0, max(float(np.max(np.abs(r))) for r in ref))
        if diff > 1e-4 * scale:
            raise PolicyFileError(onnx_path, f"exported outputs differ from torch's by {diff:.3g}")
        if card_source is not None:
            # the card names the published file and its digest: made from the checked file, then
            # both are published, the card last
            cfg, run_dir = card_source
            from scanrl.agents.policy_card import make_card, write_card

            made = make_card(tmp, env=cfg.env, algorithm=src.algo, network=cfg.extractor, source=policy_zip,
                             config=dataclasses.asdict(cfg), run_dir=run_dir)
            made.update(name=onnx_path.stem, file=onnx_path.name)
    if card_source is not None:
        write_card(onnx_path, made)
    return diff


def _card_source(policy_zip: str | Path, env_config: str | Path | None):
    """(the training config, its run directory or None) that a card of ``policy_zip`` is made
    from; a PolicyFileError naming the options where there is none."""
    from scanrl.agents.policy_card import run_dir_of
    from scanrl.agents.runconfig import load_config

    if env_config is not None:
        return load_config(env_config), run_dir_of(policy_zip)
    run_dir = run_dir_of(policy_zip)
    if run_dir is None:
        raise PolicyFileError(policy_zip, "no config.toml in its run directory, so its card cannot say which env it "
                                          "drives: give the training config it was trained with (--env CONFIG), "
                                          "or export it without a card (--no-card)")
    return load_config(run_dir / "config.toml"), run_dir
