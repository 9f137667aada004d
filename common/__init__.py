"""Physics-free helpers shared by fem, cmg, coupling and pipelines (imports none of them).

- `common.dofs`: DOF directions and their units, ``"point+DIR"`` labels, DOF specs.
- `common.rotations`: R_x, R_y, R_z (batched), blockdiag(R, R), skew, rigid point transfer.
- `common.files`: atomic file writing (text, HDF5, any writer), output-file root attributes, TOML input
  files, SHA-256 of a file.
- `common.version`: the software version written into output files.
- `common.h5layout`: the xarray-openable HDF5 writer (named dimensions, coordinates, units), imported on use.
- `common.cli`: ``--set key=value`` values, angle lists, the exit-code-2 error exit.
"""

from .cli import EXIT_BAD_INPUT, exit_bad_input, parse_angles, parse_overrides, parse_value
from .dofs import DIRECTIONS, DOF_UNITS, DofSpec, LabelError, check_unique, expand_spec, parse_label, point_labels
from .files import atomic_h5, atomic_text, atomic_write, file_sha256, read_toml, write_root_attrs
from .rotations import block_rotation, point_transfer, rotation_x, rotation_y, rotation_z, skew
from .version import software_version

__all__ = [
    "DIRECTIONS",
    "DOF_UNITS",
    "EXIT_BAD_INPUT",
    "DofSpec",
    "LabelError",
    "atomic_h5",
    "atomic_text",
    "atomic_write",
    "block_rotation",
    "check_unique",
    "exit_bad_input",
    "expand_spec",
    "file_sha256",
    "parse_angles",
    "parse_label",
    "parse_overrides",
    "parse_value",
    "point_labels",
    "point_transfer",
    "read_toml",
    "rotation_x",
    "rotation_y",
    "rotation_z",
    "skew",
    "software_version",
    "write_root_attrs",
]
