"""MuBlE scene JSON: lossless export/import round trip, original MuBlE files, and bad-input errors."""

from __future__ import annotations

import copy
import json
import math

import cv2
import numpy as np
import pytest
from pycocotools import mask as mask_utils

from shopvrb2 import __version__
from shopvrb2.catalog import MATERIALS, rgba
from shopvrb2.errors import DatasetFileError
from shopvrb2.io.muble import export_scenes, import_scenes, muble_to_scene, scene_to_muble
from shopvrb2.records import Camera, Directions, EncodedImage, Relationships, RLEMask, Scene, SceneObject

H, W = 48, 64


def rle(binary: np.ndarray) -> RLEMask:
    r = mask_utils.encode(np.asfortranarray(binary.astype(np.uint8)))
    return RLEMask(size=(int(r["size"][0]), int(r["size"][1])), counts=r["counts"].decode("ascii"))


def box_mask(h: int, w: int, r0: int, r1: int, c0: int, c1: int) -> np.ndarray:
    m = np.zeros((h, w), bool)
    m[r0:r1, c0:c1] = True
    return m


def png(image: np.ndarray) -> bytes:
    ok, buf = cv2.imencode(".png", image)
    assert ok
    return buf.tobytes()


def make_object(i: int, model: str, name: str, material: str, colour: str, x: float, y: float) -> SceneObject:
    mask = box_mask(H, W, 10 + i * 5, 20 + i * 5, 5 + i * 20, 15 + i * 20)
    return SceneObject(
        index=i, model=model, name=name, shape="cylindrical", size="medium-sized", scale_factor=0.6,
        material=material, colour=colour, rgba=rgba(colour, material), weight_g=138.7 + i,
        stiffness=MATERIALS[material].stiffness, movability="portable", stackable=True, stack_base=False,
        pickupable=True, position=(x, y, 0.000123), orientation=(0.9, 0.0, 0.0, 0.435890),
        yaw_deg=51.6789, bbox=(0.0486, 0.0486, 0.117), aabb_min=(x - 0.03, y - 0.03, 0.0),
        aabb_max=(x + 0.03, y + 0.03, 0.117), pixel_coords=(31.4159 + i, 22.71, 0.6805),
        visible_pixels=int(mask.sum()), mask=rle(mask),
    )


@pytest.fixture
def scene() -> Scene:
    rng = np.random.default_rng(0)
    rgb = rng.integers(0, 255, (H, W, 3), dtype=np.uint8)
    depth = rng.integers(0, 2000, (H, W), dtype=np.uint16)
    objects = [make_object(0, "glass2", "glass", "glass", "transparent", 0.49, -0.17),
               make_object(1, "mug1", "mug", "ceramic", "red", 0.55, 0.05)]
    camera = Camera(name="scene", width=W, height=H, fovy_deg=45.0, fx=57.9, fy=57.9, cx=32.0, cy=24.0,
                    position=(1.1, -0.1, 0.4), orientation=(0.5, 0.5, 0.5, 0.5),
                    world_to_camera=[float(v) for v in np.eye(4).flatten()])
    dirs = Directions(left=(0.0, -1.0, 0.0), right=(0.0, 1.0, 0.0), front=(1.0, 0.0, 0.0),
                      behind=(-1.0, 0.0, 0.0), above=(0.0, 0.0, 1.0), below=(0.0, 0.0, -1.0))
    return Scene(
        scene_id="shop-vrb2_train_000007", index=7, dataset="shop-vrb2", split="train", seed=1234, attempts=3,
        objects=objects, camera=camera, directions=dirs,
        relationships=Relationships(left=[[], [0]], right=[[1], []], front=[[1], []], behind=[[], [0]]),
        table_mask=rle(box_mask(H, W, 30, 48, 0, 64)), robot_mask=rle(box_mask(H, W, 0, 10, 0, 20)),
        image=EncodedImage(bytes=png(rgb), path="shop-vrb2_train_000007.png"),
        depth=EncodedImage(bytes=png(depth), path="shop-vrb2_train_000007_depth.png"),
    )


def test_scene_dict_has_muble_keys(scene):
    d = scene_to_muble(scene)
    assert list(d)[:10] == ["split", "image_index", "image_filename", "objects", "directions", "camera_params",
                            "lamp_params", "table", "robot", "relationships"]
    o = d["objects"][0]
    assert o["file"] == "glass2" and o["3d_coords"] == [0.49, -0.17, 0.000123] and o["weight"] is None
    assert o["orientation"] == [0.9, 0.0, 0.0, 0.43589]  # wxyz, as in MuBlE scene files
    assert o["pixel_coords"][:2] == [31, 23] and all(isinstance(v, int) for v in o["pixel_coords"][:2])
    assert o["bbox"] == {"x": 0.0486, "y": 0.0486, "z": 0.117} and o["mask"]["size"] == [H, W]
    assert d["camera_params"]["rotation_quaternion_wxyz"] == [0.5, 0.5, 0.5, 0.5]
    assert d["lamp_params"] == {} and d["table"]["mask"]["size"] == [H, W]
    json.dumps(d)  # plain JSON types only


def test_round_trip_is_lossless(scene, tmp_path):
    path = tmp_path / "scenes.json"
    other = scene.model_copy(update={"index": 8, "scene_id": "s8",
                                     "image": EncodedImage(bytes=scene.image.bytes, path="s8.png"),
                                     "depth": EncodedImage(bytes=scene.depth.bytes, path="s8_depth.png")})
    export_scenes([scene, other], path, split="train")
    doc = json.loads(path.read_text())
    assert doc["info"] == {"date": None, "version": __version__, "split": "train", "license": "CC-BY 4.0"}
    assert (tmp_path / "images" / "s8.png").read_bytes() == scene.image.bytes
    assert import_scenes(path) == [scene, other]
    first = path.read_bytes()
    export_scenes([scene, other], path, split="train")
    assert path.read_bytes() == first  # deterministic


def test_round_trip_without_images(scene, tmp_path):
    export_scenes([scene], tmp_path / "scenes.json", split="train", write_images=False)
    assert not (tmp_path / "images").exists()
    (back,) = import_scenes(tmp_path / "scenes.json")
    assert back.image == EncodedImage(bytes=b"", path=scene.image.path) and back.depth.bytes == b""
    assert back.model_copy(update={"image": scene.image, "depth": scene.depth}) == scene


def test_folder_of_single_scene_files(scene, tmp_path):
    (tmp_path / "images").mkdir()
    (tmp_path / "images" / scene.image.path).write_bytes(scene.image.bytes)
    (tmp_path / "images" / scene.depth.path).write_bytes(scene.depth.bytes)
    folder = tmp_path / "scenes"
    folder.mkdir()
    second = scene.model_copy(update={"index": 9, "scene_id": "b"})
    (folder / "b.json").write_text(json.dumps(scene_to_muble(second)))
    (folder / "a.json").write_text(json.dumps(scene_to_muble(scene)))
    assert import_scenes(folder) == [scene, second]  # sorted by name; images found in ../images
    assert import_scenes(folder / "a.json") == [scene]


def _muble_mask(r0: int, r1: int, c0: int, c1: int) -> dict:
    return rle(box_mask(480, 848, r0, r1, c0, c1)).model_dump()


def muble_object(**changes) -> dict:
    o = {"file": "glass2", "name": "glass", "shape": "cylindrical", "size": "medium-sized",
         "material": "glass", "3d_coords": [0.4905, -0.1781, 0.0],
         "orientation": [0.2764, 0.0, 0.0, 0.9610], "rotation": 147.905,
         "pixel_coords": [379, 365, 0.6805], "colour": "transparent",
         "weight_gt": 69.0, "weight": None, "movability": "portable",
         "bbox": {"x": 0.0486, "y": 0.0486, "z": 0.1170}, "scale_factor": 0.6,
         "stackable": True, "stack_base": False, "pickupable": True, "mask": _muble_mask(340, 390, 360, 400)}
    o.update(changes)
    return o


@pytest.fixture
def muble_scene() -> dict:
    """The abridged §1.9 example (NS_AP_demo_000000.json), completed with a second object."""
    second = muble_object(file="mug1", name="mug", material="ceramic", colour="red", rotation=30.0,
                          bbox={"x": 0.1, "y": 0.06, "z": 0.09}, mask=_muble_mask(300, 330, 500, 540))
    return {
        "split": "demo", "image_index": 0, "image_filename": "NS_AP_demo_000000.png",
        "objects": [muble_object(), second],
        "directions": {"behind": [-0.99985, 0.01745, 0.0], "front": [0.99985, -0.01745, 0.0],
                       "left": [-0.01745, -0.99985, 0.0], "right": [0.01745, 0.99985, 0.0],
                       "above": [0, 0, 1], "below": [0, 0, -1]},
        "camera_params": {"position": [1.1496, -0.1399, 0.2213], "rotation": [83.0, 0.0, 89.0],
                          "rotation_mode": "EulerXYZ"},
        "lamp_params": {"Lamp_Key": [3.303, -2.066, 2.179]},
        "table": {"mask": _muble_mask(200, 480, 0, 848)},
        "robot": {"mask": _muble_mask(0, 200, 0, 100)},
        "relationships": {"behind": [[1], []], "front": [[], [0]], "left": [[], [0]], "right": [[1], []]},
    }


def test_original_muble_scene(muble_scene):
    s = muble_to_scene(muble_scene)
    assert (s.scene_id, s.index, s.split, s.dataset, s.seed, s.attempts) == ("NS_AP_demo_000000", 0, "demo",
                                                                             "shop-vrb2", 0, 0)
    assert s.image == EncodedImage(bytes=b"", path="NS_AP_demo_000000.png") and s.depth.bytes == b""
    g, m = s.objects
    assert g.rgba == rgba("transparent", "glass") and m.stiffness == MATERIALS["ceramic"].stiffness
    assert g.yaw_deg == 147.905 and g.visible_pixels == 50 * 40 and g.pixel_coords == (379.0, 365.0, 0.6805)
    assert g.aabb_min[2] == 0.0 and g.aabb_max[2] == pytest.approx(0.117)
    hx = (math.cos(math.radians(30)) * 0.1 + math.sin(math.radians(30)) * 0.06) / 2  # rotated footprint
    assert m.aabb_max[0] - m.aabb_min[0] == pytest.approx(2 * hx, abs=1e-5)
    c = s.camera
    assert (c.width, c.height, c.cx, c.cy) == (848, 480, 424.0, 240.0) and c.fx == c.fy
    assert c.fovy_deg == pytest.approx(math.degrees(2 * math.atan(240 / c.fx)))
    # the camera reproduces the stored projection of the glass (pixel_coords of the §1.9 example)
    ext = np.asarray(c.world_to_camera).reshape(4, 4)
    p = ext[:3, :3] @ np.asarray(g.position) + ext[:3, 3]
    assert p[2] == pytest.approx(0.6805, abs=1e-3)
    assert c.fx * p[0] / p[2] + c.cx == pytest.approx(379, abs=1)
    assert c.fy * p[1] / p[2] + c.cy == pytest.approx(365, abs=1)
    # the orientation quaternion (camera-to-world, looking along -z) agrees with the extrinsics
    w, x, y, z = c.orientation
    forward = -np.array([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)])
    assert forward == pytest.approx(ext[2, :3], abs=1e-5)
    assert forward[:2] / np.linalg.norm(forward[:2]) == pytest.approx(s.directions.behind[:2], abs=1e-4)


def test_original_muble_file_export_again(muble_scene, tmp_path):
    (tmp_path / "NS_AP_demo_000000.json").write_text(json.dumps(muble_scene))
    (s,) = import_scenes(tmp_path)
    export_scenes([s], tmp_path / "out" / "scenes.json", split="demo")
    assert import_scenes(tmp_path / "out" / "scenes.json") == [s]


def _write(tmp_path, doc) -> object:
    path = tmp_path / "scenes.json"
    path.write_text(doc if isinstance(doc, str) else json.dumps(doc))
    return path


def test_not_json(tmp_path):
    with pytest.raises(DatasetFileError, match=r"^scenes\.json: not JSON"):
        import_scenes(_write(tmp_path, "{not json"))


def test_missing_field(muble_scene, tmp_path):
    doc = {"info": {}, "scenes": [muble_scene, copy.deepcopy(muble_scene)]}
    del doc["scenes"][1]["objects"][1]["weight_gt"]
    with pytest.raises(DatasetFileError) as exc:
        import_scenes(_write(tmp_path, doc))
    assert str(exc.value) == "scenes.json: scene 1: object 1: missing field 'weight_gt'"


def test_wrong_type(muble_scene, tmp_path):
    muble_scene["objects"][0]["3d_coords"] = "here"
    with pytest.raises(DatasetFileError, match=r"^scenes\.json: scene 0: object 0: field '3d_coords'"):
        import_scenes(_write(tmp_path, muble_scene))
    muble_scene["objects"][0]["3d_coords"] = [0.5, 0.0, 0.0]
    del muble_scene["camera_params"]["rotation"]
    with pytest.raises(DatasetFileError, match=r"^scenes\.json: scene 0: missing field 'camera_params\.rotation'"):
        import_scenes(_write(tmp_path, muble_scene))


def test_unknown_colour(muble_scene, tmp_path):
    muble_scene["objects"][1]["colour"] = "mauve"
    with pytest.raises(DatasetFileError, match=r"^scenes\.json: scene 0: object 1: field 'colour': .*'mauve'"):
        import_scenes(_write(tmp_path, muble_scene))
