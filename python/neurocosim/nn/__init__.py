"""neurocosim.nn: the steady-state inverse neural network NN⁻¹ (F, z, x_D, x_B) → (L, V) (S1 Ch. II–III, §5.2.1).

* `network`     – InverseNet: 4-5-2 tanh–tanh net, ±1 scaling, the weight numbering of S1 §2.2 (Fig. 2.3).
* `marquardt`   – the bounded Levenberg–Marquardt routine MARQUARDT of S1 App. B (§2.6.4–2.7).
* `train`       – batch LM training with restarts, validation logging / early stopping, NRMSE.
* `onnx_export` – ONNX (opset 17, double) export, import and onnxruntime prediction.
"""
from .marquardt import STATUS_MESSAGES, MarquardtResult, forward_difference_jacobian, marquardt
from .network import (DEFAULT_INPUT_NAMES, DEFAULT_INPUT_UNITS, DEFAULT_OUTPUT_NAMES, DEFAULT_OUTPUT_UNITS,
                      WEIGHT_LAYOUT, InverseNet, ranges_from_data, weight_count, weight_labels)
from .onnx_export import OnnxPredictor, from_onnx, load_onnx, metadata_props, save_onnx, to_onnx
from .train import RestartSummary, TrainResult, hidden_size_study, nrmse, train_inverse_net

__all__ = [
    "InverseNet", "weight_count", "weight_labels", "ranges_from_data", "WEIGHT_LAYOUT",
    "DEFAULT_INPUT_NAMES", "DEFAULT_INPUT_UNITS", "DEFAULT_OUTPUT_NAMES", "DEFAULT_OUTPUT_UNITS",
    "marquardt", "MarquardtResult", "STATUS_MESSAGES", "forward_difference_jacobian",
    "train_inverse_net", "TrainResult", "RestartSummary", "nrmse", "hidden_size_study",
    "to_onnx", "from_onnx", "save_onnx", "load_onnx", "metadata_props", "OnnxPredictor",
]
