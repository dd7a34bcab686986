"""Compatibility module: the track layer lives in _spectra, _profile and _sampling."""

from ._profile import TrackProfile as TrackProfile
from ._profile import wheelset_offsets as wheelset_offsets
from ._sampling import sample_track as sample_track
from ._spectra import *  # noqa: F403
from ._spectra import __all__ as _spectra_all

__all__ = list(_spectra_all) + ["TrackProfile", "wheelset_offsets", "sample_track"]
