"""`dexgrasp eval perception` end to end on a tiny scene set: the report's shape and its numbers' sense."""

import argparse
import json

import pytest

from services.cli import eval_perception
from services.perception.evaluation import aggregate


def _parser():
    parser = argparse.ArgumentParser(prog="dexgrasp")
    sub = parser.add_subparsers(dest="command", required=True)
    eval_perception.register(sub.add_parser("eval").add_subparsers(dest="eval_command", required=True))
    return parser


def test_eval_perception_writes_per_item_and_aggregated(tmp_path):
    out = tmp_path / "report.json"
    args = _parser().parse_args(["eval", "perception", "--split", "single-seen", "--count", "2", "--seed", "1",
                                 "--size", "320x240", "--episodes", "1", "--disturbed", "1", "--out", str(out)])
    assert args.func(args) == 0
    report = json.loads(out.read_text())
    seg = report["per_item"]["segmentation"]
    assert len(seg) == 2 and all(0.0 <= row["iou"] <= 1.0 for row in seg)
    assert report["aggregated"]["white_table/white"]["objects"] == 2
    assert report["aggregated"]["all"]["mean_iou"] > 0.7
    (episode,) = report["per_item"]["tracking"]
    assert episode["frames"] > 60 and "recovery_s" in episode and episode["disturbed_at_frame"] == 25
    assert 0.0 <= report["aggregated"]["all"]["track_mean_iou"] <= 1.0


def test_eval_needs_a_split_or_a_scene_file(tmp_path):
    from dexgrasp_client.errors import InvalidArgument

    args = _parser().parse_args(["eval", "perception", "--out", str(tmp_path / "x.json")])
    with pytest.raises(InvalidArgument, match="--split or --scenes"):
        args.func(args)


def test_aggregate_groups_by_condition():
    seg = [dict(condition="a/white", iou=1.0, latency_ms=5), dict(condition="a/white", iou=0.5, latency_ms=7),
           dict(condition="b/dark", iou=0.0, latency_ms=9)]
    track = [dict(condition="a/white", track_iou=0.8, step_ms_p50=3, recovery_s=0.5),
             dict(condition="a/white", track_iou=0.6, step_ms_p50=5, recovery_s=None)]
    result = aggregate(seg, track)
    assert result["a/white"]["mean_iou"] == 0.75 and result["b/dark"]["iou_below_0_5"] == 1
    assert result["all"]["objects"] == 3
    assert result["a/white"]["track_mean_iou"] == 0.7
    assert result["a/white"]["recovered_within_1s"] == 1 and result["a/white"]["never_recovered"] == 1


def test_recorded_episodes_are_kept_and_read_back_unchanged(tmp_path, monkeypatch):
    import numpy as np

    from services.perception import evaluation
    from sim_robot.splits import generate

    scene = generate("single-seen", 1, 3)[0]
    first = evaluation.cached_episode(tmp_path, scene, 5, disturb=True, camera_size=(160, 120))
    (kept,) = tmp_path.glob("*.npz")

    def no_recording(*args, **kwargs):
        raise AssertionError("recorded again")

    monkeypatch.setattr(evaluation, "record_episode", no_recording)
    again = evaluation.cached_episode(tmp_path, scene, 5, disturb=True, camera_size=(160, 120))
    assert again.moved_at == first.moved_at == evaluation.DISTURB_STEP and again.target == first.target
    assert len(again.frames) == len(first.frames) and np.array_equal(again.frames[-1], first.frames[-1])
    assert all(np.array_equal(a, b) for a, b in zip(again.masks, first.masks))
    assert all(np.array_equal(a, b) for a, b in zip(again.robot_masks, first.robot_masks))
    # The arm is in view and never where the target is seen.
    assert again.robot_masks[-1].any() and not any((r & m).any() for r, m in zip(again.robot_masks, again.masks))
    # Another seed is another episode: recorded, not read back.
    with pytest.raises(AssertionError, match="recorded again"):
        evaluation.cached_episode(tmp_path, scene, 6, disturb=True, camera_size=(160, 120))
    assert list(tmp_path.glob("*.npz")) == [kept]


def test_a_loosened_box_contains_the_tight_one_and_stays_in_the_image():
    import numpy as np

    from services.perception.evaluation import loosened

    rng = np.random.default_rng(0)
    tight = np.array([10.0, 20.0, 50.0, 40.0])
    boxes = np.array([loosened(tight, 0.3, rng, (56, 60)) for _ in range(200)])
    assert (boxes[:, :2] <= tight[:2]).all() and (boxes[:, 2:] >= tight[2:]).all()
    assert (boxes >= 0).all() and (boxes[:, 2] <= 56).all() and (boxes[:, 3] <= 60).all()
    # Up to 30 % of the width (40 px) per side: the left edge moves by 0..12 px, about 6 on average.
    assert 4.5 < np.mean(tight[0] - boxes[:, 0]) < 7.5 and np.max(tight[0] - boxes[:, 0]) <= 12.0


def test_an_arm_sweeping_over_a_ball_at_rest_leaves_the_whole_ball_tracked():
    """A recorded held-out episode (seed 2, zigzag pad): the hand passed over the grey ball, the sweep read as
    motion, and the cut after it held only the ball's highlight for the rest of the grasp (IoU 0.50); the
    ball still showed where it rested, as it did, and is its whole self again (0.96)."""
    from services.perception import service
    from services.perception.evaluation import record_episode, track_episode
    from sim_robot.splits import generate

    scene = generate("unseen-backgrounds", 12, 2)[9]
    episode = record_episode(scene, 2 + 9)
    perception = service.build_core(service.Settings())
    row = track_episode(perception, episode, robot_masks=True)
    assert row["track_iou"] > 0.85, row["ious"]


def test_a_black_ball_pushed_over_the_black_mouse_pad_is_found_where_it_went():
    """A recorded held-out episode (seed 2, black mouse pad): the ball pushed 4 cm differs from the pad by a
    few levels, which an absolute change level reads as no change — the track stayed on its old place and
    never found it again (IoU 0.31, no recovery). Judged relative to brightness, the push is seen at once."""
    from services.perception import service
    from services.perception.evaluation import record_episode, track_episode
    from sim_robot.splits import generate

    scene = generate("unseen-backgrounds", 12, 2)[0]
    episode = record_episode(scene, 2, disturb=True)
    perception = service.build_core(service.Settings())
    row = track_episode(perception, episode, robot_masks=True)
    assert row["recovery_s"] is not None and row["recovery_s"] <= 1.0, row["ious"]
    assert row["track_iou"] > 0.65, row["ious"]


def test_under_the_disco_light_an_object_lost_while_the_arm_passes_is_held_where_its_outline_still_shows():
    """A recorded episode (seed 3, disco light): the arm swept over the purple box, the recoloured box matched
    neither the cut nor the colour search, and the track stayed empty while the box sat where it was (IoU
    0.23). Its outline still shows there, so the rest silhouette is held until the hand takes it."""
    from services.perception import service
    from services.perception.evaluation import record_episode, track_episode
    from sim_robot.splits import generate

    scene = generate("unseen-lightings", 12, 3)[6]
    episode = record_episode(scene, 3 + 6)
    perception = service.build_core(service.Settings())
    row = track_episode(perception, episode, robot_masks=True)
    assert row["track_iou"] > 0.6, row["ious"]


def test_what_shows_of_a_lifted_object_beside_the_fingers_stays_tracked():
    """A recorded held-out episode (seed 4, zigzag pad): the white-and-green cup, pushed and then lifted, shows
    as a 50–200 px wedge beside the fingers; GrabCut wiped the wedge out (its outline costs more than its few
    pixels gain) and the track stayed empty for the 43 frames to the end (IoU 0.37). The region of the cup's
    colours touching the hand is the answer then."""
    from services.perception import service
    from services.perception.evaluation import record_episode, track_episode
    from sim_robot.splits import generate

    scene = generate("unseen-backgrounds", 12, 4)[3]
    episode = record_episode(scene, 4 + 3, disturb=True)
    perception = service.build_core(service.Settings())
    row = track_episode(perception, episode, robot_masks=True)
    assert row["track_iou"] > 0.55, row["ious"]
    assert row["ious"][-20:].count(0.0) == 0, row["ious"]


def test_an_object_coming_into_view_in_the_hand_is_found_as_it_emerges():
    """A recorded held-out episode (seed 4, wooden board): the white pudding cup, hidden in the hand for 15
    frames, comes into view beside the fingers as it is lifted, in colours the colour model reads as barely the
    cup's against the arm's (posterior near 0.5, under the 0.6 the search needs); the track held a part of it
    (IoU 0.25–0.52) for six frames. Beside the robot, what changed since rest and is no shadow is taken at 0.5."""
    from services.perception import service
    from services.perception.evaluation import record_episode, track_episode
    from sim_robot.splits import generate

    scene = generate("unseen-backgrounds", 12, 4)[4]
    episode = record_episode(scene, 4 + 4)
    perception = service.build_core(service.Settings())
    row = track_episode(perception, episode, robot_masks=True)
    assert min(row["ious"][-8:]) > 0.7, row["ious"]
