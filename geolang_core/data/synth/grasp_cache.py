"""The physics grasp labels of every (instance, rest pose), computed once and placed into scenes.

An object in a scene is matched to one of its instance's rest poses by its shape: the rest pose's
surface points, turned about the vertical, must lie on the scene object's (within
``MATCH_TOLERANCE`` on average). Matching shapes, not orientations, lets a ball or a can that
rolled while settling reuse its rest pose's trials. The turn and the shift that match carry the
rest pose's grasps into the scene. An object that matches no rest pose (it leans on another)
gets no grasps: no trial alone on a table shows how it is held.

Entries live in memory for the process, and on disk when a folder is given: one JSON per entry,
written atomically, in a folder named by the fingerprint of the constants and the code they come
from; a worker that finds an entry being computed by another waits for it. An entry depends only
on its instance, its rest pose, the constants and that code, so labels never depend on which
scene, worker or earlier run computed it.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np
import pybullet as p

from geolang_core.data.synth import bodies, geometry, grasp_candidates, grasp_trials, objects, physics
from geolang_core.data.synth.geometry import instance_points
from geolang_core.data.synth.grasp_candidates import Candidate, principal_yaw
from geolang_core.data.synth.grasp_trials import (
    REST_ROTATIONS,
    RestPoseGrasps,
    TrialGrasp,
    label_rest_pose,
    rest_poses,
    settle_alone,
)
from geolang_core.data.synth.objects import INSTANCES
from geolang_core.data.synth.physics import GRIPPER, LABEL_TRIALS, PHYSICS, Gripper, LabelTrials
from geolang_core.sim import execute as execute_module
from geolang_core.sim import gripper as gripper_module
from geolang_core.sim.params import TRIAL, TrialParams
from geolang_core.transforms import quaternion_to_matrix, rotation_about_z

# m, mean distance between matched surface points: a sample spacing, so a teddy caught mid-rock
# when its scene stopped settling still matches its rest pose, and a box on another face does not.
MATCH_TOLERANCE = 0.006
MATCH_POINTS = 300
LOCK_WAIT = 300.0  # s a worker waits for an entry another is computing, then computes it itself
# The code a label depends on: a change to any of these makes a new cache folder.
SOURCES = (grasp_candidates, grasp_trials, bodies, geometry, objects, physics, gripper_module, execute_module)


def fingerprint(gripper: Gripper, params: TrialParams, trials: LabelTrials) -> str:
    """Short hash of everything a label depends on besides the instance and its rest pose: the
    constants, the sampler's, trials' and bodies' code, and the pybullet version."""
    digest = hashlib.sha1(repr((asdict(gripper), asdict(params), asdict(trials), asdict(PHYSICS))).encode())
    digest.update(str(p.getAPIVersion()).encode())
    for module in SOURCES:
        digest.update(Path(module.__file__).read_bytes())
    return digest.hexdigest()[:12]


def _entry_to_json(e: RestPoseGrasps) -> dict:
    return {
        'name': e.name,
        'rest': e.rest,
        'position': list(e.position),
        'quaternion': list(e.quaternion),
        'tried': e.tried,
        'spec': repr(INSTANCES[e.name]),
        'grasps': [{**asdict(g.candidate), 'slip': g.slip, 'twist': g.twist} for g in e.grasps],
    }


def _entry_from_json(d: dict) -> RestPoseGrasps:
    grasps = tuple(
        TrialGrasp(
            Candidate(tuple(g['centre']), g['yaw'], g['opening'], g['object_width']), g['slip'], g['twist']
        )
        for g in d['grasps']
    )
    return RestPoseGrasps(
        d['name'], d['rest'], tuple(d['position']), tuple(d['quaternion']), grasps, d['tried']
    )


def _chamfer(a: np.ndarray, b: np.ndarray) -> float:
    d = np.linalg.norm(a[:, None, :] - b[None, :, :], axis=2)
    return 0.5 * float(d.min(axis=1).mean() + d.min(axis=0).mean())


def match_yaw(
    name: str, R_rest: np.ndarray, R_scene: np.ndarray, tolerance: float = MATCH_TOLERANCE
) -> float | None:
    """The turn about the vertical that lays the rest pose's shape onto the scene's, or None."""
    pts = instance_points(name)
    pts = pts[:: max(1, len(pts) // MATCH_POINTS)]
    rest, scene = pts @ R_rest.T, pts @ R_scene.T
    d = R_scene @ R_rest.T
    tries = [math.atan2(d[1, 0] - d[0, 1], d[0, 0] + d[1, 1])]
    turn = principal_yaw(scene[:, :2]) - principal_yaw(rest[:, :2])
    tries += [turn, turn + math.pi]
    best, best_yaw = math.inf, 0.0
    for yaw in tries:
        cost = _chamfer(rest @ rotation_about_z(yaw).T, scene)
        if cost < best:
            best, best_yaw = cost, yaw
    return best_yaw if best <= tolerance else None


class GraspCache:
    """Physics grasp labels per (instance, rest pose), in memory and optionally under ``folder``."""

    def __init__(
        self,
        folder: Path | None = None,
        gripper: Gripper = GRIPPER,
        params: TrialParams = TRIAL,
        trials: LabelTrials = LABEL_TRIALS,
    ) -> None:
        self.gripper, self.params, self.trials = gripper, params, trials
        self.key = fingerprint(gripper, params, trials)
        self.folder = Path(folder) / self.key if folder is not None else None
        self._entries: dict[tuple[str, str], RestPoseGrasps] = {}
        self._rests: dict[tuple[str, str], np.ndarray] = {}
        self._client: int | None = None

    def client(self) -> int:
        """This cache's own DIRECT pybullet client (the scene's world is never touched)."""
        if self._client is None:
            self._client = p.connect(p.DIRECT)
        return self._client

    def close(self) -> None:
        if self._client is not None:
            p.disconnect(self._client)
            self._client = None

    def rest_rotation(self, name: str, rest: str) -> np.ndarray:
        """Where the instance settles alone in rest pose ``rest`` (cheap: one object, no trials)."""
        if (name, rest) not in self._rests:
            entry = self._entries.get((name, rest)) or self._load(name, rest)
            if entry is not None:
                self._rests[(name, rest)] = entry.rotation
            else:
                _, quat = settle_alone(self.client(), name, REST_ROTATIONS[rest])
                self._rests[(name, rest)] = quaternion_to_matrix(quat)
        return self._rests[(name, rest)]

    def _path(self, name: str, rest: str) -> Path | None:
        return self.folder / f'{name}.{rest}.json' if self.folder is not None else None

    def _load(self, name: str, rest: str) -> RestPoseGrasps | None:
        path = self._path(name, rest)
        if path is None or not path.exists():
            return None
        entry = _entry_from_json(json.loads(path.read_text()))
        self._entries[(name, rest)] = entry
        return entry

    def entry(self, name: str, rest: str, wait: bool = True) -> RestPoseGrasps | None:
        """The trials' successes of ``name`` in ``rest`` (computed once, shared through the folder);
        with ``wait=False``, None while another process is computing it."""
        if (name, rest) in self._entries:
            return self._entries[(name, rest)]
        path = self._path(name, rest)
        if path is None:
            entry = label_rest_pose(self.client(), name, rest, self.gripper, self.params, self.trials)
            self._entries[(name, rest)] = entry
            return entry
        path.parent.mkdir(parents=True, exist_ok=True)
        lock = path.with_suffix('.lock')
        deadline = time.monotonic() + LOCK_WAIT
        while True:
            loaded = self._load(name, rest)
            if loaded is not None:
                return loaded
            try:
                fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
                break
            except FileExistsError:
                if not wait:
                    return None
                if time.monotonic() > deadline or time.time() - _mtime(lock) > LOCK_WAIT:
                    lock.unlink(missing_ok=True)  # its owner died: take it over
                time.sleep(0.05)
        try:
            entry = label_rest_pose(self.client(), name, rest, self.gripper, self.params, self.trials)
            tmp = path.with_suffix(f'.{os.getpid()}.tmp')
            tmp.write_text(json.dumps(_entry_to_json(entry)) + '\n')
            os.replace(tmp, path)
        finally:
            os.close(fd)
            lock.unlink(missing_ok=True)
        self._entries[(name, rest)] = entry
        return entry

    def match(self, name: str, quaternion: np.ndarray) -> tuple[str, float] | None:
        """(rest pose, turn about the vertical) of instance ``name`` at a scene orientation, or None."""
        R_scene = quaternion_to_matrix(np.asarray(quaternion))
        for rest in rest_poses(name):
            yaw = match_yaw(name, self.rest_rotation(name, rest), R_scene)
            if yaw is not None:
                return rest, yaw
        return None

    def prefetch(self, keys: list[tuple[str, str]]) -> None:
        """Make sure these entries exist: first those no other process is computing, then the rest
        (so two workers starting together split the work instead of waiting on each other)."""
        pending = [k for k in dict.fromkeys(keys) if self.entry(*k, wait=False) is None]
        for key in pending:
            self.entry(*key)

    def placed(
        self, name: str, position: np.ndarray, quaternion: np.ndarray
    ) -> list[tuple[TrialGrasp, np.ndarray, float]] | None:
        """The labels of instance ``name`` at a scene pose, as (trial grasp, world centre, world yaw);
        None when the pose matches none of the instance's rest poses."""
        found = self.match(name, quaternion)
        if found is not None:
            rest, yaw = found
            entry = self.entry(name, rest)
            Rz = rotation_about_z(yaw)
            origin = np.asarray(entry.position)
            out = []
            for g in entry.grasps:
                centre = Rz @ (np.asarray(g.candidate.centre) - origin) + np.asarray(position)
                out.append((g, centre, (g.candidate.yaw + yaw) % math.pi))
            return out
        return None


def _mtime(path: Path) -> float:
    try:
        return path.stat().st_mtime
    except FileNotFoundError:
        return time.time()
