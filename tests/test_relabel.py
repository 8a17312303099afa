"""neurocosim.nn.relabel: a committed net's texts rewritten by today's exporter, weights bit for bit."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import onnx
import pytest
from onnx import numpy_helper

from neurocosim.nn.onnx_export import load_onnx, metadata_props, save_onnx
from neurocosim.nn.relabel import main, relabel

NET = Path(__file__).resolve().parents[1] / "fmus" / "models" / "Chemostat" / "forward.onnx"


def _weights(path: Path) -> dict:
    return {t.name: numpy_helper.to_array(t).tobytes() for t in onnx.load_model(str(path)).graph.initializer}


def test_relabel_replaces_the_model_text_and_keeps_the_weights(tmp_path: Path) -> None:
    out = relabel(NET, tmp_path / "net.onnx", model_text="a new description")
    props = metadata_props(onnx.load_model(str(out)))
    assert props["model"] == "a new description"
    assert _weights(out) == _weights(NET)
    net_a, meta_a = load_onnx(NET)
    net_b, meta_b = load_onnx(out)
    assert np.array_equal(net_a.weights, net_b.weights)
    assert {k: v for k, v in meta_a.items() if k != "model"} == {k: v for k, v in meta_b.items() if k != "model"}


def test_relabel_refuses_a_model_text_for_a_net_without_one(tmp_path: Path) -> None:
    net, meta = load_onnx(NET)
    meta.pop("model")
    src = save_onnx(net, tmp_path / "plain.onnx", meta)
    with pytest.raises(ValueError, match="no 'model' metadata"):
        relabel(src, tmp_path / "out.onnx", model_text="x")
    assert not (tmp_path / "out.onnx").exists()


def test_cli_reports_a_missing_file_with_exit_1(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    assert main([str(tmp_path / "missing.onnx"), "--out", str(tmp_path)]) == 1
    assert "error:" in capsys.readouterr().err
