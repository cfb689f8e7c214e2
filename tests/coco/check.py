"""Check a parallax dataset's COCO annotations with pycocotools itself.

For each dataset folder given: COCO() loads annotations/coco_1.json and coco_2.json; every
view of every pair is an image of the file, named and sized as its label says; every object
visible in the view's id PNG has exactly one annotation, and no other annotation exists;
annToMask of each annotation equals the id PNG's mask of that object pixel for pixel, and its
`area` and `bbox` equal the mask's pixel count and pycocotools' toBbox (first/last column and
row); the target's annotation is flagged and has the label's `target_pixels`. Both files list
the same categories.

Usage: python check.py DATASET...   Prints "coco: N passed, M failed"; exits 1 on a failure.
"""

import contextlib
import io
import json
import os
import sys

import numpy as np
from PIL import Image
from pycocotools import mask as mask_utils
from pycocotools.coco import COCO

passed = 0
failed = 0


def check(ok, what):
    global passed, failed
    if ok:
        passed += 1
    else:
        failed += 1
        print(f"FAILED: {what}", file=sys.stderr)
    return ok


def read_ids(path):
    image = Image.open(path)
    ids = np.array(image)
    if ids.dtype != np.uint16:
        ids = ids.astype(np.uint16)
    return ids


def check_view(dataset, coco, label, camera, name):
    view = label["cameras"][camera]
    index = label["index"]
    image = coco.imgs.get(index)
    if not check(image is not None, f"{name}: no image {index}"):
        return
    size = view["image_size"]
    check(
        image["file_name"] == view["image"]
        and (image["width"], image["height"]) == (size["width"], size["height"]),
        f"{name}: image {index} is {image}, the label says {view['image']} {size}",
    )
    ids = read_ids(os.path.join(dataset, view["ids"]))
    visible = sorted(int(v) for v in np.unique(ids) if v != 0)
    anns = coco.loadAnns(coco.getAnnIds(imgIds=[index]))
    check(
        sorted(a["parallax_id"] for a in anns) == visible,
        f"{name}: image {index}: annotated ids {sorted(a['parallax_id'] for a in anns)} "
        f"but the id PNG shows {visible}",
    )
    targets = [a for a in anns if a["parallax_target"]]
    check(
        len(targets) == 1
        and targets[0]["parallax_id"] == label["target"]["id"]
        and targets[0]["area"] == view["target_pixels"],
        f"{name}: image {index}: target annotations {[(a['parallax_id'], a['area']) for a in targets]}, "
        f"label target {label['target']['id']} with {view['target_pixels']} pixels",
    )
    for ann in anns:
        what = f"{name}: annotation {ann['id']} (image {index}, object {ann['parallax_object']})"
        want = (ids == ann["parallax_id"]).astype(np.uint8)
        got = coco.annToMask(ann)
        rle = coco.annToRLE(ann)
        ys, xs = np.nonzero(want)
        bbox = [int(xs.min()), int(ys.min()), int(xs.max() - xs.min() + 1), int(ys.max() - ys.min() + 1)]
        ok = (
            got.shape == want.shape
            and np.array_equal(got, want)
            and ann["area"] == int(want.sum()) == int(mask_utils.area(rle))
            and list(ann["bbox"]) == bbox == [int(v) for v in mask_utils.toBbox(rle)]
            and ann["bbox"][2] > 0
            and ann["bbox"][3] > 0
            and ann["iscrowd"] == 0
            and ann["category_id"] in coco.cats
        )
        if not ok:
            diff = int((got != want).sum()) if got.shape == want.shape else "shape"
            what += f": {diff} pixels differ, area {ann['area']} vs {int(want.sum())}, bbox {ann['bbox']} vs {bbox}"
        check(ok, what)


def check_dataset(dataset):
    with open(os.path.join(dataset, "index.jsonl")) as f:
        labels = [json.loads(line)["label"] for line in f if line.strip()]
    categories = []
    for camera in (0, 1):
        name = os.path.join(dataset, f"annotations/coco_{camera + 1}.json")
        try:
            # COCO() prints its progress; only the checks' outcome is wanted here.
            with contextlib.redirect_stdout(io.StringIO()):
                coco = COCO(name)
        except Exception as e:  # noqa: BLE001 - any load failure is a failed check
            check(False, f"{name}: COCO() cannot load it: {e}")
            continue
        check(len(coco.imgs) == len(labels), f"{name}: {len(coco.imgs)} images for {len(labels)} pairs")
        categories.append(coco.dataset["categories"])
        for path in labels:
            with open(os.path.join(dataset, path)) as f:
                check_view(dataset, coco, json.load(f), camera, name)
    check(len(categories) == 2 and categories[0] == categories[1], f"{dataset}: the two files' categories differ")


def main():
    if len(sys.argv) < 2:
        print(__doc__, file=sys.stderr)
        return 2
    for dataset in sys.argv[1:]:
        check_dataset(dataset)
    print(f"coco: {passed} passed, {failed} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
