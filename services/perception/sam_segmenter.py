"""SAM through transformers (`SamModel` + `SamProcessor`) from a local directory: the paper's box → mask step.

Prompted with the box, asked for several masks (multimask output), the one with the best predicted IoU is
kept and that prediction is the score. Weights come only from `model_dir` (no hub access at run time). Without
torchvision, transformers' `SamProcessor` falls back to its PIL image processor, which this path uses; torch
and transformers are imported here only, so the offline default needs neither.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from dexgrasp_client.errors import FailedPrecondition


class SamSegmenter:
    name = "sam"

    def __init__(self, model_dir: Path | str, *, device: str = "cpu") -> None:
        model_dir = Path(model_dir)
        if not (model_dir / "config.json").is_file():
            raise FailedPrecondition(f"sam_model_dir {model_dir}: no config.json; expected a directory written by "
                                     "SamModel.save_pretrained and SamProcessor.save_pretrained")
        try:
            import torch
            from transformers import SamModel, SamProcessor
        except ImportError as exc:
            raise FailedPrecondition(f"the sam segmenter needs torch and transformers (the `models` extra: "
                                     f"pip install '.[models]'): {exc}") from None
        self._torch = torch
        self.device = device
        self.model = SamModel.from_pretrained(model_dir, local_files_only=True).to(device).eval()
        self.processor = SamProcessor.from_pretrained(model_dir, local_files_only=True)

    def segment(self, image: np.ndarray, box: np.ndarray) -> tuple[np.ndarray, float]:
        torch = self._torch
        inputs = self.processor(images=image, input_boxes=[[[float(v) for v in box]]], return_tensors="pt")
        sizes = inputs.pop("original_sizes"), inputs.pop("reshaped_input_sizes")
        with torch.inference_mode():
            outputs = self.model(**{k: v.to(self.device) for k, v in inputs.items()}, multimask_output=True)
        masks = self.processor.image_processor.post_process_masks(outputs.pred_masks.cpu(), *sizes)[0][0]  # [k,H,W]
        scores = outputs.iou_scores.cpu()[0, 0]  # [k]
        best = int(torch.argmax(scores))
        return masks[best].numpy().astype(bool), float(scores[best].clamp(0, 1))
