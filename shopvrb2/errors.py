"""The error hierarchy. The CLI turns each of these into a one-line message and exit code 2."""

from __future__ import annotations


class ShopVRB2Error(Exception):
    """Base class of every error shopvrb2 raises on purpose."""


class InvalidInputError(ShopVRB2Error, ValueError):
    """A user-supplied argument or setting is out of range or malformed."""


class UnregisteredName(InvalidInputError, KeyError):
    """A name (object set, executor, ...) that no registry knows."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0])


class OutputDirError(ShopVRB2Error):
    """The output folder cannot be used: it holds other files or a dataset made with other settings."""


class DatasetFileError(ShopVRB2Error):
    """A dataset file (shard, manifest, MuBlE JSON) is missing, corrupt or of an unknown format."""


class CatalogError(ShopVRB2Error):
    """An object catalog entry is malformed."""


class TemplateError(ShopVRB2Error):
    """An instruction template file is malformed."""


class PlacementError(ShopVRB2Error):
    """A scene could not be placed within its attempt budget (retryable with the next derived seed)."""


class RenderError(ShopVRB2Error):
    """Offscreen rendering is unavailable or misconfigured."""
