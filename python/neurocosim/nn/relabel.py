"""Rewrite an exported net's descriptive texts without retraining it.

    python3 -m neurocosim.nn.relabel SRC.onnx [...] --out DIR [--model TEXT]

Each SRC is read back with `load_onnx` (weights exact) and written again by today's `to_onnx`, so
the ONNX doc strings and the weight-layout description are what the exporter writes now; `--model`
replaces the caller's `model` metadata text. The weights, ranges, units and every other metadata
value stay bit for bit (checked before writing). Retraining is not an option for a text fix: LM on
another machine lands a few ulps away, and every result computed with the net would move.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import List, Optional

import onnx
from onnx import numpy_helper

from .onnx_export import load_onnx, save_onnx


def _initializers(path: Path) -> dict:
    return {t.name: numpy_helper.to_array(t) for t in onnx.load_model(str(path)).graph.initializer}


def relabel(src: Path, dst: Path, model_text: Optional[str] = None) -> Path:
    """Write `src` again to `dst` with today's descriptions (and `model_text`, if given)."""
    net, meta = load_onnx(src)
    if model_text is not None:
        if "model" not in meta:
            raise ValueError(f"{src}: has no 'model' metadata to replace")
        meta["model"] = model_text
    before = _initializers(src)
    dst.parent.mkdir(parents=True, exist_ok=True)
    tmp = dst.with_name(dst.name + ".tmp")
    save_onnx(net, tmp, meta)
    after = _initializers(tmp)
    if before.keys() != after.keys() or any(before[k].tobytes() != after[k].tobytes() for k in before):
        tmp.unlink()
        raise RuntimeError(f"{src}: the weights would change on rewriting; nothing written")
    tmp.replace(dst)
    return dst


def main(argv: Optional[List[str]] = None) -> int:
    ap = argparse.ArgumentParser(prog="python3 -m neurocosim.nn.relabel", description=__doc__.split("\n\n")[0])
    ap.add_argument("src", nargs="+", type=Path, help="exported nets (.onnx)")
    ap.add_argument("--out", type=Path, required=True, help="folder for the rewritten nets (same file names)")
    ap.add_argument("--model", default=None, help="new text of the 'model' metadata")
    args = ap.parse_args(argv)
    for src in args.src:
        try:
            print(relabel(src, args.out / src.name, args.model))
        except (OSError, ValueError, RuntimeError) as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
