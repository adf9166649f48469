"""File output: whole-file (atomic) writes and the force CSV format."""

from .atomic import atomic_path, atomic_write_files, atomic_write_text
from .forces_csv import FORCES_HEADER, forces_csv_text, read_forces_csv, write_forces_csv

__all__ = [
    "FORCES_HEADER", "atomic_path", "atomic_write_files", "atomic_write_text",
    "forces_csv_text", "read_forces_csv", "write_forces_csv",
]
