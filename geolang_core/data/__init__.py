"""Datasets in OCID-VLG layout: the reader, the letterbox, the grasp targets and batching.

The synthetic generator lives in ``geolang_core.data.synth`` and writes the same layout.
"""

from geolang_core.data.collate import collate
from geolang_core.data.letterbox import letterbox_affine
from geolang_core.data.ocid_vlg import (
    EXPRESSION_TYPES,
    SPLITS,
    VERSIONS,
    OCIDVLGDataset,
    load_depth,
    load_instance_map,
    load_rgb,
    load_rgbd,
    read_expressions,
)
from geolang_core.data.targets import grasp_target_maps, letterbox_targets

__all__ = [
    'EXPRESSION_TYPES',
    'SPLITS',
    'VERSIONS',
    'OCIDVLGDataset',
    'collate',
    'grasp_target_maps',
    'letterbox_affine',
    'letterbox_targets',
    'load_depth',
    'load_instance_map',
    'load_rgb',
    'load_rgbd',
    'read_expressions',
]
