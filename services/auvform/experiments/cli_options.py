"""Command-line options of the experiment verbs (`sweep`, `study`, `tune`).

Kept apart from the implementations so that building the parser imports nothing heavy.
"""

from __future__ import annotations

import argparse
from pathlib import Path


def add_sweep_arguments(p: argparse.ArgumentParser) -> None:
    """Options of `auvsim sweep`."""
    p.add_argument("mission", type=Path)
    p.add_argument("--out", type=Path, required=True)


def add_study_arguments(p: argparse.ArgumentParser) -> None:
    """Options of `auvsim study`."""
    p.add_argument("study", type=Path)
    p.add_argument("--out", type=Path, required=True)


def add_tune_arguments(p: argparse.ArgumentParser) -> None:
    """Options of `auvsim tune`."""
    p.add_argument("mission", type=Path)
