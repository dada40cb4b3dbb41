"""SAM 2's streaming video tracker through transformers (`Sam2VideoModel`) from a local directory.

A track is one `Sam2VideoInferenceSession` fed a frame at a time: the first frame with the object's mask as the
prompt (a conditioning frame), every later frame alone; the model attends to the memories of the last frames
and answers the object's mask logits and an "object appears" logit, whose sigmoid is the confidence. The session
keeps every frame and every output it was given, so frames and outputs older than the model's memory reaches
(`num_maskmem` frames of mask memory, `max_object_pointers_in_encoder` of object pointers) are dropped after
each step, which keeps a long session's memory bounded. The checkpoint must be a `sam2_video` one (the memory
attention and encoder are part of it).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from dexgrasp_client.errors import FailedPrecondition

from .sam2_inputs import Sam2Inputs, check_model_dir, model_type

OBJECT_ID = 1  # a track follows one object


class Sam2VideoTracker:
    name = "sam2"

    def __init__(self, model_dir: Path | str, *, device: str = "cpu") -> None:
        model_dir = check_model_dir(model_dir, "Sam2VideoModel")
        if model_type(model_dir) != "sam2_video":
            raise FailedPrecondition(f"sam2_model_dir {model_dir}: model_type {model_type(model_dir)!r}; the sam2 "
                                     "tracker needs a 'sam2_video' checkpoint (with the memory attention and encoder)")
        try:
            import torch
            from transformers import Sam2VideoModel
            from transformers.models.sam2_video.modeling_sam2_video import Sam2VideoInferenceSession
        except ImportError as exc:
            raise FailedPrecondition(f"the sam2 tracker needs torch and transformers (the `models` extra: "
                                     f"pip install '.[models]'): {exc}") from None
        self._torch = torch
        self._session_type = Sam2VideoInferenceSession
        self.device = device
        self.model = Sam2VideoModel.from_pretrained(model_dir, local_files_only=True).to(device).eval()
        self.inputs = Sam2Inputs.for_checkpoint(model_dir, self.model.config.image_size, device)
        config = self.model.config
        self.memory_frames = max(config.num_maskmem, config.max_object_pointers_in_encoder)

    def start(self, image: np.ndarray, mask: np.ndarray) -> "Sam2VideoTrack":
        return Sam2VideoTrack(self, image, mask)


class Sam2VideoTrack:
    def __init__(self, tracker: Sam2VideoTracker, image: np.ndarray, mask: np.ndarray) -> None:
        self._tracker = tracker
        self._shape = image.shape
        self._session = tracker._session_type(video_height=image.shape[0], video_width=image.shape[1],
                                              inference_device=tracker.device, inference_state_device=tracker.device,
                                              video_storage_device=tracker.device,
                                              dtype=tracker._torch.float32)
        index = self._session.obj_id_to_idx(OBJECT_ID)
        self._session.add_mask_inputs(index, 0, tracker.inputs.mask_prompt(mask))
        self._session.obj_with_new_inputs = [OBJECT_ID]
        self._frame = 0
        self._run(image)

    def _run(self, image: np.ndarray):
        tracker = self._tracker
        with tracker._torch.inference_mode():
            output = tracker.model(inference_session=self._session, frame=tracker.inputs.pixels(image),
                                   frame_idx=self._frame)
        self._forget_before(self._frame - tracker.memory_frames + 1)
        self._frame += 1
        return output

    def _forget_before(self, oldest: int) -> None:
        session = self._session
        for frame in [f for f in session.processed_frames if f < self._frame]:
            del session.processed_frames[frame]  # features of the current frame are cached; pixels not needed
        for outputs in session.output_dict_per_obj.values():
            for frame in [f for f in outputs["non_cond_frame_outputs"] if f < oldest]:
                del outputs["non_cond_frame_outputs"][frame]
        for tracked in session.frames_tracked_per_obj.values():
            for frame in [f for f in tracked if f < oldest]:
                del tracked[frame]

    def step(self, image: np.ndarray, robot: np.ndarray | None = None) -> tuple[np.ndarray, float]:
        output = self._run(image)
        mask = self._tracker.inputs.masks(output.pred_masks[0, 0], self._shape)
        confidence = float(self._tracker._torch.sigmoid(output.object_score_logits.reshape(-1)[0]))
        return mask, confidence

    def close(self) -> None:
        self._session = None
