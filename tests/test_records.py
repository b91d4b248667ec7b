"""Schema derivation: the Arrow schema, the HF features and the row round trip all come from the records."""

import datasets
import pyarrow as pa

from shopvrb2.io.shards import encode_shard, record_schema
from shopvrb2.records import Scene, arrow_schema, field_table, hf_features


def test_arrow_schema_has_a_column_per_field():
    schema = arrow_schema(Scene)
    assert schema.names == list(Scene.model_fields)
    assert schema.field("image").type == pa.struct([("bytes", pa.binary()), ("path", pa.string())])
    objects = schema.field("objects").type
    assert pa.types.is_list(objects) and objects.value_type.get_field_index("weight_g") >= 0


def test_hf_features_match_the_arrow_schema():
    features = datasets.Features.from_dict(hf_features(Scene))
    assert isinstance(features["image"], datasets.Image) and isinstance(features["depth"], datasets.Image)
    # datasets keeps metadata features only when their Arrow type equals the file's
    restored = datasets.Features.from_arrow_schema(record_schema())
    assert isinstance(restored["image"], datasets.Image)


def test_scene_round_trips_through_a_row(small_scenes):
    scene = small_scenes[0]
    assert Scene.model_validate(scene.model_dump()) == scene


def test_shard_encoding_is_deterministic(small_scenes):
    assert encode_shard(small_scenes[:2]) == encode_shard(small_scenes[:2])


def test_field_table_documents_nested_columns():
    paths = [row[0] for row in field_table(Scene)]
    assert "objects[].weight_g" in paths and "camera.fx" in paths and "image" in paths
