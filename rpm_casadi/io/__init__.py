"""File input and output: size-capped reads of regular files or standard input, whole-file
(atomic) writes and multi-file transactions, where a path leads (file, stream, standard output),
the force CSV, the dynamic-manipulability CSV and the force-capability CSV."""

from .atomic import AtomicFiles, atomic_path, atomic_write_files, atomic_write_text
from .capability_csv import CAPABILITY_HEADER, capability_csv_text, read_capability_csv, write_capability_csv
from .dme_csv import DME_HEADER, dme_csv_text, read_dme_csv, write_dme_csv
from .forces_csv import FORCES_HEADER, forces_csv_text, read_forces_csv, write_forces_csv
from .inputs import MOTION_FILE_LIMIT, PARAMETER_FILE_LIMIT, read_input_bytes, read_input_text
from .motion_csv import MotionTable, read_motion_csv
from .table import read_table, table_text
from .targets import STDOUT_NAMES, check_output_paths, final_path, is_stdout, output_kind

__all__ = [
    "AtomicFiles", "CAPABILITY_HEADER", "DME_HEADER", "FORCES_HEADER", "MOTION_FILE_LIMIT", "MotionTable",
    "PARAMETER_FILE_LIMIT", "STDOUT_NAMES", "atomic_path",
    "atomic_write_files", "atomic_write_text", "capability_csv_text", "check_output_paths", "dme_csv_text",
    "final_path", "forces_csv_text", "is_stdout", "output_kind", "read_capability_csv", "read_dme_csv",
    "read_forces_csv", "read_input_bytes", "read_input_text", "read_motion_csv", "read_table", "table_text",
    "write_capability_csv", "write_dme_csv", "write_forces_csv",
]
