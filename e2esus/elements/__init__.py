"""Elements: modules mapping port forces to port accelerations."""

from .base import Element, ExtraOutput, Stamp
from .mass import PointMass
from .sources import DisplacementSource
from .stiff_wire import StiffWire
from .wire import Wire

__all__ = ["Element", "Stamp", "ExtraOutput", "PointMass", "Wire", "StiffWire", "DisplacementSource"]
