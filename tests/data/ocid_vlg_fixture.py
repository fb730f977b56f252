"""A tiny hand-made dataset in the real OCID-VLG layout, written into a temporary folder.

Two 480x640 frames in two OCID-style sequences. Frame A shows a red box (instance 1) and a blue box
(instance 3); frame B shows one green box (instance 2). Every grasp is written as hand-computed OCID
corners, with the rectangle it must decode to next to it.
"""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np

H, W = 480, 640
SEQ_A = 'ARID20/table/top/seq01'
SEQ_B = 'ARID10/floor/bottom/seq03'
IM_A = 'result_2018-08-21-10-00-00.png'
IM_B = 'result_2018-08-22-15-30-00.png'

# Red box, x 200..300, y 150..250, 550 mm away; a depth hole at x 205..214, y 155..164.
RED_BOX = (200, 150, 100, 100)
# Blue box, x 400..480, y 300..400, 520 mm.
BLUE_BOX = (400, 300, 80, 100)
# Green box in frame B, x 100..160, y 50..130, 500 mm.
GREEN_BOX = (100, 50, 60, 80)

# OCID corners p1..p4 (p1->p4 = opening axis, p1->p2 = jaw) and the expected [cx, cy, w, h, theta_deg].
RED_GRASPS = [
    ([[220, 190], [220, 210], [280, 210], [280, 190]], [250.0, 200.0, 60.0, 20.0, 0.0]),
    # opening axis pointing up the screen: 90 degrees
    ([[240, 230], [260, 230], [260, 170], [240, 170]], [250.0, 200.0, 60.0, 20.0, 90.0]),
]
# p1->p4 = (40, -40): up and to the right, 45 degrees counter-clockwise on screen.
BLUE_GRASPS = [
    ([[415, 365], [425, 375], [465, 335], [455, 325]], [440.0, 350.0, 40 * 2**0.5, 10 * 2**0.5, 45.0]),
]
# p1->p4 = (30, 30): down and to the right, -45 degrees.
GREEN_GRASPS = [
    ([[105, 95], [95, 105], [125, 135], [135, 125]], [115.0, 115.0, 30 * 2**0.5, 10 * 2**0.5, -45.0]),
]


def _item(image_filename, question, qid, target, answer, box, grasps, **extra):
    return {
        'image_filename': image_filename,
        'question': question,
        'question_index': qid,
        'target': target,
        'answer': answer,
        'box': list(box),
        'grasps': [corners for corners, _ in grasps],
        'program': [{'type': 'scene', 'inputs': [], 'value_inputs': []}],
        **extra,
    }


def _write_frame(
    root: Path, seq: str, im: str, boxes: list[tuple[tuple[int, int, int, int], int, tuple, int]]
):
    rgb = np.full((H, W, 3), 90, np.uint8)  # grey table (RGB)
    depth = np.full((H, W), 600, np.uint16)  # table at 600 mm
    ids = np.zeros((H, W), np.uint8)
    for (x, y, w, h), instance, colour, depth_mm in boxes:
        rgb[y : y + h, x : x + w] = colour
        depth[y : y + h, x : x + w] = depth_mm
        ids[y : y + h, x : x + w] = instance
    for sub in ('rgb', 'depth', 'seg_mask_instances_combi'):
        (root / seq / sub).mkdir(parents=True, exist_ok=True)
    return rgb, depth, ids


def write_ocid_vlg_fixture(root: Path) -> Path:
    """Write the fixture under ``root`` and return it."""
    root = Path(root)
    rgb, depth, ids = _write_frame(
        root, SEQ_A, IM_A, [(RED_BOX, 1, (220, 30, 30), 550), (BLUE_BOX, 3, (30, 40, 210), 520)]
    )
    depth[155:165, 205:215] = 0  # a hole, as a D405/Kinect leaves them
    _save(root, SEQ_A, IM_A, rgb, depth, ids)
    rgb, depth, ids = _write_frame(root, SEQ_B, IM_B, [(GREEN_BOX, 2, (40, 200, 40), 500)])
    _save(root, SEQ_B, IM_B, rgb, depth, ids)
    meta_dir = root / SEQ_A / 'meta'
    meta_dir.mkdir(parents=True)
    (meta_dir / f'{Path(IM_A).stem}.json').write_text(json.dumps({'camera': {'fx': 433.0}, 'scene': 7}))

    frame_a, frame_b = f'{SEQ_A},{IM_A}', f'{SEQ_B},{IM_B}'
    train = [
        _item(frame_a, 'the red box', 11, 'box_1', 1, RED_BOX, RED_GRASPS, type='attribute'),
        _item(frame_a, 'the box on the right', 12, 'box_3', 3, BLUE_BOX, BLUE_GRASPS),
        _item(frame_b, 'pick the green box', 13, 'box_2', 2, GREEN_BOX, GREEN_GRASPS, type='name'),
    ]
    test = [
        _item(frame_a, 'the blue box', 21, 'box_3', 3, BLUE_BOX, BLUE_GRASPS),
        _item(frame_b, 'the box', 22, 'box_2', 2, GREEN_BOX, GREEN_GRASPS),
    ]
    refer = root / 'refer' / 'multiple'
    refer.mkdir(parents=True)
    for split, items in (('train', train), ('val', train[:1]), ('test', test)):
        (refer / f'{split}_expressions.json').write_text(json.dumps({'info': {}, 'data': items}))
    # CROG's per-type test indices, with its abbreviations.
    (refer / 'refer_types.json').write_text(json.dumps({'attr': [0], 'name': [1]}))
    return root


def _save(root: Path, seq: str, im: str, rgb: np.ndarray, depth: np.ndarray, ids: np.ndarray) -> None:
    base = root / seq
    assert cv2.imwrite(str(base / 'rgb' / im), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    assert cv2.imwrite(str(base / 'depth' / im), depth)
    assert cv2.imwrite(str(base / 'seg_mask_instances_combi' / im), ids)
