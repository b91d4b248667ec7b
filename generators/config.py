"""Scene-generation settings: one validated record, part of the dataset manifest (same settings → same bytes)."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from shopvrb2.catalog import OBJECT_SETS

SPLITS = ("train", "val", "test")
#: Full benchmark sizes: SHOP-VRB2 has 12000 scenes (1000/100/100 per family); YCB-VRB 30 test scenes.
DEFAULT_SCENES = {"shop-vrb2": 12000, "ycb-vrb": 30}
DEFAULT_SPLIT_RATIOS = {"shop-vrb2": (10.0, 1.0, 1.0), "ycb-vrb": (0.0, 0.0, 1.0)}


class SceneSettings(BaseModel):
    """How one scene is sampled, placed, settled and rendered."""

    model_config = ConfigDict(frozen=True, extra="forbid")
    min_objects: int = Field(4, ge=1, le=8)
    max_objects: int = Field(5, ge=1, le=8)
    x_range: tuple[float, float] = (0.30, 0.70)
    y_range: tuple[float, float] = (-0.30, 0.30)
    margin: float = Field(0.045, ge=0.0, description="minimum gap between object footprints, metres")
    weight_profile: Literal["default", "muble"] = Field(
        "default", description="hidden properties: 'default' (per-object contents, wall, density and soft/firm "
                               "variants; shopvrb2.catalog.hidden) or 'muble' (the original nominal × scale × (1 ± jitter))")
    min_weight_gap: float = Field(0.05, ge=0.0, lt=0.5, description="minimum relative weight difference in a scene ('muble' profile; the default profile keeps weights two sensor tolerances apart)")
    weight_jitter: float = Field(0.05, ge=0.0, lt=0.5, description="weights are nominal × scale × (1 ± jitter)")
    stiffness_jitter: float = Field(0.2, ge=0.0, lt=0.9, description="stiffness = material nominal × (1 ± jitter)")
    min_pixels: int = Field(50, ge=1, description="every object must cover at least this many pixels")
    settle_s: float = Field(1.0, gt=0.0, description="most simulated seconds the objects may take to come to rest")
    max_retries: int = Field(50, ge=1, description="pose draws per object before the scene is re-sampled")
    max_attempts: int = Field(200, ge=1, description="placements tried before giving up with PlacementError")
    width: int = Field(640, ge=64, le=1920)
    height: int = Field(480, ge=48, le=1080)
    png_compression: int = Field(1, ge=0, le=9)
    msaa: int = Field(0, ge=0, le=8)

    @model_validator(mode="after")
    def _ordered(self) -> SceneSettings:
        if self.min_objects > self.max_objects:
            raise ValueError(f"min_objects ({self.min_objects}) is larger than max_objects ({self.max_objects})")
        for name in ("x_range", "y_range"):
            lo, hi = getattr(self, name)
            if lo >= hi:
                raise ValueError(f"{name} must be (low, high) with low < high, got ({lo}, {hi})")
        return self


class GenerateConfig(BaseModel):
    """A whole generation job. ``workers`` and ``executor`` do not change the output and are not recorded."""

    model_config = ConfigDict(frozen=True, extra="forbid")
    dataset: str = "shop-vrb2"
    scenes: int = Field(12000, gt=0)
    seed: int = Field(0, ge=0)
    split_ratios: tuple[float, float, float] = (10.0, 1.0, 1.0)
    shard_size: int = Field(100, gt=0, le=2000, description="scenes per Parquet shard")
    families: str = Field("all", description="task families: 'all' (the 10 of Table I), '+stiffness', or a comma list")
    private_splits: tuple[str, ...] = Field(("test",), description="splits whose ground truth goes to private/")
    secret_id: str = Field("", description="keyed hash of the organiser's secret ('' = none): with a secret, the "
                                           "private splits are challenge splits drawn from it")
    sequences: bool = Field(True, description="run the oracle on every scene and write its demonstration keyframes")
    keyframe_size: tuple[int, int] = Field((320, 240), description="width, height of the keyframe images")
    keyframe_format: Literal["jpeg", "png"] = Field(
        "jpeg", description="keyframe RGB encoding: JPEG (about 10 ms less per keyframe, a quarter of the bytes) or "
                            "lossless PNG; depth is always 16-bit PNG and masks COCO RLE")
    keyframe_jpeg_quality: int = Field(95, ge=50, le=100)
    scene: SceneSettings = SceneSettings()
    levels: tuple[str, ...] = Field((), description="generalisation levels (templates/heldout/levels.yaml): one "
                                                    "private test split each, after the i.i.d. splits")
    level_episodes: int = Field(100, gt=0, description="episodes per family of each level split")
    test_first: bool = Field(False, description="number the test split's scenes first (0, 1, ...), so they are the "
                                                "scenes of a test-only job with the same seed, and train/val after them")

    @model_validator(mode="after")
    def _shard_fits(self) -> GenerateConfig:
        # PNG RGB + depth measure about 1.1 bytes per pixel; keep a shard well under the 500 MB HF guideline
        estimate_mb = self.shard_size * self.scene.width * self.scene.height * 1.6 / 1e6
        if estimate_mb > 500:
            raise ValueError(f"shard_size {self.shard_size} at {self.scene.width}x{self.scene.height} would make "
                             f"shards of about {estimate_mb:.0f} MB; use at most {int(self.shard_size * 500 / estimate_mb)}")
        return self

    @model_validator(mode="after")
    def _known_families(self) -> GenerateConfig:
        from shopvrb2.generators.templates import resolve_families

        resolve_families(self.families, self.scene.weight_profile)  # raises with the known names
        return self

    @field_validator("levels")
    @classmethod
    def _known_levels(cls, v: tuple[str, ...]) -> tuple[str, ...]:
        from shopvrb2.generators.levels import resolve_levels

        return tuple(level.name for level in resolve_levels(",".join(v)))  # canonical names, in level order

    @model_validator(mode="after")
    def _levels_fit(self) -> GenerateConfig:
        if self.levels and self.dataset != "shop-vrb2":
            raise ValueError(f"--levels are defined for shop-vrb2, not {self.dataset}")
        if "heldout_phrasings" in self.levels:
            from shopvrb2.generators.phrasings import heldout_phrasings
            from shopvrb2.generators.templates import resolve_families

            frames = heldout_phrasings()["texts"]
            missing = [t.family for t in resolve_families(self.families, self.scene.weight_profile) if t.family not in frames]
            if missing:
                raise ValueError(f"level heldout_phrasings has no held-out frames for {', '.join(missing)} "
                                 "(templates/heldout/phrasings.yaml); leave the level or the family out")
        from shopvrb2.generators.levels import resolve_levels
        from shopvrb2.generators.templates import resolve_families

        for level in resolve_levels(",".join(self.levels)):
            if level.kind == "compositions" and not level.templates(resolve_families(self.families, self.scene.weight_profile)):
                pairs = ", ".join(f"{a}+{b}" for a, b in level.compositions)
                raise ValueError(f"level {level.name} composes two generated families ({pairs}); with families "
                                 f"{self.families!r} it has none: add both families of a pair or leave the level out")
        return self

    @field_validator("dataset")
    @classmethod
    def _known_dataset(cls, v: str) -> str:
        OBJECT_SETS.get(v)  # raises UnregisteredName with the available names
        if v == "shop-vrb2-instances":
            raise ValueError("shop-vrb2-instances holds the held-out instances of a generalisation level; generate "
                             "it with --dataset shop-vrb2 --levels heldout_instances")
        return v

    @field_validator("split_ratios")
    @classmethod
    def _positive_ratios(cls, v: tuple[float, float, float]) -> tuple[float, float, float]:
        if any(r < 0 for r in v) or sum(v) <= 0:
            raise ValueError(f"split ratios must be non-negative and not all zero, got {v}")
        return v

    @property
    def split_names(self) -> tuple[str, ...]:
        """train, val, test, then the level splits."""
        return (*SPLITS, *self.levels)

    def split_kind(self, split: str) -> str:
        """``public``, ``reproducible`` (private, regenerable from the public seed) or ``challenge`` (from the secret).
        A level split is a test split: published as ``test`` is."""
        if split in self.levels:
            split = "test"
        if split not in self.private_splits:
            return "public"
        return "challenge" if self.secret_id else "reproducible"

    def recorded(self) -> dict:
        """The settings that determine the output bytes (stored in the manifest, checked on resume)."""
        exclude = set() if self.levels else {"levels", "level_episodes"}
        return self.model_dump(mode="json", exclude=exclude | (set() if self.test_first else {"test_first"}))
