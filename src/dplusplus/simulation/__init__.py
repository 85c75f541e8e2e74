"""The simulator: sense, decide, check, move."""

from .navigate import IllegalMoveError, NavResult, Simulator, check_move, navigate

__all__ = ["IllegalMoveError", "NavResult", "Simulator", "check_move", "navigate"]
