"""Guideway geometry: segments, PI method, vertical profile, frames, point tables, validation."""

from atn_viz.geometry.frames import Frames
from atn_viz.geometry.guideway import Guideway

__all__ = ["Frames", "Guideway"]
