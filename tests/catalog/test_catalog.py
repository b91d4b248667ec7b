"""The SHOP-VRB2 and YCB-VRB catalogs: contents, attribute rules, validation errors, geometry."""

import pytest

from shopvrb2.catalog import MATERIALS, PALETTE, get_object_set, load_object_set
from shopvrb2.errors import CatalogError

CATEGORY_FLAGS = {
    "bowl": {"stackable", "stack_base", "pickupable"},
    "glass": {"stackable", "pickupable"}, "mug": {"stackable", "pickupable"}, "soda can": {"stackable", "pickupable"},
    "thermos": {"pickupable"}, "wine glass": {"pickupable"},
    "plate": {"stack_base"}, "chopping board": {"stack_base"}, "baking tray": {"stack_base"}, "food box": {"stack_base"},
}


def test_shop_vrb2_has_26_models_in_10_categories_with_the_reference_flags():
    shop = get_object_set("shop-vrb2")
    assert len(shop.objects) == 26
    assert {o.name for o in shop.objects} == set(CATEGORY_FLAGS)
    for spec in shop.objects:
        assert set(spec.flags) == CATEGORY_FLAGS[spec.name], spec.key
    assert len(PALETTE) == 7
    assert {spec.key for spec in shop.objects if len(spec.sizes) == 2} == {
        "baking_tray2", "bowl2", "chopping_board1", "food_box2", "glass3", "mug1", "plate2"}


def test_ycb_vrb_has_9_objects_with_published_masses():
    ycb = get_object_set("ycb-vrb")
    assert len(ycb.objects) == 9
    assert ycb.by_key["005_tomato_soup_can"].weight_g == 349
    assert ycb.scale_factor(ycb.by_key["025_mug"], "medium-sized") == 1.0


def test_sizes_scale_geometry_and_weight():
    shop = get_object_set("shop-vrb2")
    bowl = shop.by_key["bowl2"]
    big, small = shop.shape_of(bowl, "medium-sized"), shop.shape_of(bowl, "small")
    assert small.bbox[0] == pytest.approx(0.75 * big.bbox[0])
    assert shop.scale_factor(bowl, "small") == 0.45 and shop.scale_factor(bowl, "medium-sized") == 0.6


def test_hollow_objects_have_many_convex_parts():
    shop = get_object_set("shop-vrb2")
    for key in ("bowl1", "glass1", "plate1", "mug1", "wine_glass1", "baking_tray1"):
        spec = shop.by_key[key]
        assert len(shop.shape_of(spec, spec.sizes[0]).collision) >= 5, key


def test_every_material_has_visual_and_physical_parameters():
    assert MATERIALS["glass"].alpha < 1 and MATERIALS["metal"].specular > MATERIALS["rubber"].specular
    assert MATERIALS["rubber"].stiffness < MATERIALS["metal"].stiffness


@pytest.mark.parametrize("entry, message", [
    ("{key: cup1, name: cup, shape: x, weight_g: 100, geometry: {fn: box, length: 0.1, width: 0.1, height: 0.1}, "
     "material: unobtainium, colour: red, sizes: [small]}", "object 'cup1': field 'material'"),
    ("{key: cup1, name: cup, shape: x, weight_g: -3, geometry: {fn: box, length: 0.1, width: 0.1, height: 0.1}, "
     "material: metal, colour: red, sizes: [small]}", "object 'cup1': field 'weight_g'"),
    ("{key: cup1, name: cup, shape: x, weight_g: 100, geometry: {fn: blob}, material: metal, colour: red, sizes: [small]}",
     "geometry.fn 'blob' is not a shape function"),
    ("{key: cup1, name: cup, shape: x, weight_g: 100, geometry: {fn: box, length: 0.1}, material: metal, colour: red, sizes: [small]}",
     "bad geometry for shape 'box'"),
])
def test_malformed_entries_name_the_file_entry_and_field(tmp_path, entry, message):
    path = tmp_path / "bad.yaml"
    path.write_text(f"dataset: bad\nsize_scales: {{bigger: 1.0, smaller: 0.75}}\nobjects:\n  - {entry}\n")
    with pytest.raises(CatalogError) as info:
        load_object_set(path)
    assert "bad.yaml" in str(info.value) and message in str(info.value)
    assert "\n" not in str(info.value)
