"""Perception metrics: COCO mask AP (pycocotools), recall at IoU 0.5 of instance masks, and one pair's mask IoU."""

from __future__ import annotations

import contextlib
import io

import numpy as np
from pycocotools import mask as mask_utils
from pycocotools.coco import COCO
from pycocotools.cocoeval import COCOeval


def _rle(mask: np.ndarray) -> dict:
    rle = mask_utils.encode(np.asfortranarray(mask.astype(np.uint8)))
    rle["counts"] = rle["counts"].decode("ascii")
    return rle


def mask_iou(a: np.ndarray, b: np.ndarray) -> float:
    """Intersection over union of two boolean masks (0 for two empty masks)."""
    return float((a & b).sum() / max(1, (a | b).sum()))


def recall_at(truth: list[list[np.ndarray]], predicted: list[list[np.ndarray]], iou: float = 0.5) -> float:
    """Share of ground-truth masks that some predicted mask of the same frame overlaps with IoU >= ``iou``."""
    hit = total = 0
    for gts, preds in zip(truth, predicted, strict=True):
        total += len(gts)
        if not gts or not preds:
            continue
        ious = mask_utils.iou([_rle(p) for p in preds], [_rle(g) for g in gts], [0] * len(gts))
        hit += int(np.sum(np.asarray(ious).max(0) >= iou))
    return hit / max(1, total)


def mask_ap(truth: list[list[np.ndarray]], predicted: list[list[tuple[np.ndarray, float]]]) -> dict[str, float]:
    """COCO segm AP (IoU 0.5:0.95) and AP at IoU 0.5, one class ('object'), all areas."""
    if not any(truth):
        return {"mask_ap": 0.0, "mask_ap50": 0.0}
    height, width = next(g for gts in truth for g in gts).shape
    images, annotations, results = [], [], []
    for k, (gts, preds) in enumerate(zip(truth, predicted, strict=True)):
        images.append({"id": k, "height": height, "width": width})
        for g in gts:
            rle = _rle(g)
            annotations.append({"id": len(annotations) + 1, "image_id": k, "category_id": 1, "segmentation": rle,
                                "area": float(g.sum()), "bbox": list(mask_utils.toBbox(rle)), "iscrowd": 0})
        results.extend({"image_id": k, "category_id": 1, "segmentation": _rle(m), "score": s} for m, s in preds)
    with contextlib.redirect_stdout(io.StringIO()):
        coco = COCO()
        coco.dataset = {"images": images, "annotations": annotations, "categories": [{"id": 1, "name": "object"}]}
        coco.createIndex()
        if not results:
            return {"mask_ap": 0.0, "mask_ap50": 0.0}
        evaluation = COCOeval(coco, coco.loadRes(results), "segm")
        evaluation.params.maxDets = [1, 10, 100]
        evaluation.evaluate()
        evaluation.accumulate()
        evaluation.summarize()
    return {"mask_ap": float(evaluation.stats[0]), "mask_ap50": float(evaluation.stats[1])}
