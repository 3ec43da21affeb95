"""Writes rendered tabletop scenes in the BOP layout of YCB-Video
(docs/data_formats.md#bop-ycb-video).

Per scene folder: rgb/{im:06d}.png, mask/ and mask_visib/{im:06d}_{gt:06d}.png (0/255, one per
instance, hidden instances included), scene_gt.json, scene_gt_info.json, scene_camera.json.
Image ids start at 1, as in YCB-Video. Depth is not written (no reader uses it).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from fastsegm.atomic import write_json
from fastsegm.data.synth.frames import Frame
from fastsegm.data.synth.image_files import save_png

DEPTH_SCALE = 0.1      # as YCB-Video's scene_camera.json (no depth is written)


def bbox_xywh(mask: np.ndarray) -> list[int]:
    """BOP box of a mask: [xmin, ymin, xmax - xmin, ymax - ymin] over pixel indices (no +1);
    [-1, -1, -1, -1] for an empty mask."""
    rows = np.flatnonzero(mask.any(axis=1))
    cols = np.flatnonzero(mask.any(axis=0))
    if rows.size == 0:
        return [-1, -1, -1, -1]
    return [int(cols[0]), int(rows[0]), int(cols[-1] - cols[0]), int(rows[-1] - rows[0])]


def write_bop_scene(scene_dir: Path, cam_k: np.ndarray, frames: list[Frame]) -> dict[str, int]:
    """Write one scene's frames under `scene_dir` (created). Returns counts: images, instances,
    hidden (instances with no visible pixel)."""
    for sub in ("rgb", "mask", "mask_visib"):
        (scene_dir / sub).mkdir(parents=True, exist_ok=True)
    scene_gt, scene_gt_info, scene_camera = {}, {}, {}
    counts = {"images": 0, "instances": 0, "hidden": 0}
    for im_id, frame in enumerate(frames, start=1):
        save_png(scene_dir / "rgb" / f"{im_id:06d}.png", frame.image)
        gts, infos = [], []
        for gt_id, inst in enumerate(frame.instances):
            name = f"{im_id:06d}_{gt_id:06d}.png"
            save_png(scene_dir / "mask_visib" / name, inst.visible.astype(np.uint8) * 255)
            save_png(scene_dir / "mask" / name, inst.full.astype(np.uint8) * 255)
            px_all, px_visib = int(inst.full.sum()), int(inst.visible.sum())
            gts.append({"cam_R_m2c": [round(float(x), 6) for x in inst.rotation.ravel()],
                        "cam_t_m2c": [round(float(x) * 1000.0, 3) for x in inst.translation],
                        "obj_id": int(inst.class_id)})
            infos.append({"bbox_obj": bbox_xywh(inst.full), "bbox_visib": bbox_xywh(inst.visible),
                          "px_count_all": px_all, "px_count_valid": px_all, "px_count_visib": px_visib,
                          "visib_fract": round(px_visib / px_all, 6) if px_all else 0.0})
            counts["instances"] += 1
            counts["hidden"] += int(px_visib == 0)
        scene_gt[str(im_id)] = gts
        scene_gt_info[str(im_id)] = infos
        scene_camera[str(im_id)] = {"cam_K": [float(x) for x in cam_k.ravel()], "depth_scale": DEPTH_SCALE}
        counts["images"] += 1
    write_json(scene_dir / "scene_gt.json", scene_gt)
    write_json(scene_dir / "scene_gt_info.json", scene_gt_info)
    write_json(scene_dir / "scene_camera.json", scene_camera)
    return counts


def keyframe_lines(scene_ids: list[int], n_frames: int, step: int) -> list[str]:
    """Keyframe list in the original YCB-Video format `0048/000001`: frames 1, 1 + step, ...
    of each scene, scenes in the given order."""
    return [f"{scene:04d}/{im:06d}" for scene in scene_ids for im in range(1, n_frames + 1, step)]
