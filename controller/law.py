"""Where the laws' interface lived before `controller.laws.base`: the same names, for law
files written against this module (`from controller.law import TorqueBounds`). New code
imports `controller.laws.base`."""

from controller.laws.base import Command, ControlLaw, ControlOutput, LawTable, TorqueBounds

__all__ = ["Command", "ControlLaw", "ControlOutput", "LawTable", "TorqueBounds"]
