"""What produced a bag: its provenance, as MCAP metadata and attachments.

``traction run`` writes a provenance file (YAML) before it starts the graph::

    metadata:      # short strings: the MCAP metadata record "traction"
      scenario: fig6_9_active_passive
      graph: embedded
      drivetrain: branched
      version: 0.9.0
      source_digest: 3f2a...   # the campaign's digest of the deciding packages' sources and data files
      created_utc: ...         # when the run started, UTC (ISO 8601)
    attachments:   # texts: one MCAP attachment each (media type application/yaml)
      scenario.yaml: ...
      parameters.yaml: ...     # every node's parameters as the run set them, in ROS parameter-file form
      graph.yaml: ...
      drivetrain.yaml: ...

and passes it to the recorder (parameter ``provenance_file``), which writes both right after the file's
header, so that a bag cut short keeps them. rosbag2 keeps its own metadata the same way (record
``rosbag2``). The message definitions are the schema records (complete ``ros2msg`` texts) already.
:func:`read_provenance` reads them back (``traction inspect``, ``traction inspect BAG --scenario``).
"""

from __future__ import annotations

import struct
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO

import yaml
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Attachment, Metadata
from mcap.stream_reader import StreamReader

from traction_contract.errors import BagError, ParameterError

#: the name of the bag's metadata record of what produced it
RECORD = "traction"
#: the attachments' media type (every one is a YAML text)
MEDIA_TYPE = "application/yaml"
#: the attachment holding the scenario (``traction inspect BAG --scenario`` prints it)
SCENARIO = "scenario.yaml"


@dataclass(frozen=True)
class Provenance:
    """A bag's provenance: ``metadata`` (name -> short string) and ``attachments`` (name -> text)."""

    metadata: Mapping[str, str] = field(default_factory=dict)
    attachments: Mapping[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for part in ("metadata", "attachments"):
            values = getattr(self, part)
            if not isinstance(values, Mapping):
                raise ParameterError(f"provenance {part} must be a mapping of names to strings, got {values!r}")
            for key, value in values.items():
                if not (isinstance(key, str) and key and isinstance(value, str)):
                    raise ParameterError(f"provenance {part}.{key}: must be a string, got {value!r}")


def write_provenance_file(path: Path, provenance: Provenance) -> Path:
    """Write ``provenance`` as the recorder's ``provenance_file`` (YAML); returns ``path``."""
    data = {"metadata": dict(provenance.metadata), "attachments": dict(provenance.attachments)}
    path.write_text(yaml.safe_dump(data, sort_keys=False, allow_unicode=True))
    return path


def load_provenance_file(path: str | Path) -> Provenance:
    """The recorder's ``provenance_file``; a missing or malformed file raises naming the parameter and path."""
    where = f"parameter provenance_file {str(path)!r}"
    try:
        data = yaml.safe_load(Path(path).read_text())
    except OSError as exc:
        raise ParameterError(f"{where}: cannot read it ({exc.strerror or exc})") from exc
    except yaml.YAMLError as exc:
        raise ParameterError(f"{where}: not YAML ({exc})") from exc
    if not isinstance(data, dict) or set(data) - {"metadata", "attachments"}:
        raise ParameterError(f"{where}: must be a mapping with 'metadata' and 'attachments', got {data!r:.80}")
    try:
        return Provenance(data.get("metadata") or {}, data.get("attachments") or {})
    except ParameterError as exc:
        raise ParameterError(f"{where}: {exc}") from None


def read_provenance(path: str | Path) -> Provenance | None:
    """The provenance of the bag at ``path`` (``None`` for a bag without one: written before it existed, or by
    ``traction record``). A finished bag is read from its summary; a bag cut short, record by record up to the
    damage (the recorder writes the provenance first)."""
    try:
        with open(path, "rb") as f:
            found = _from_summary(f)
            if found is None:
                f.seek(0)
                found = _streamed(f)
    except OSError as exc:
        raise BagError(f"cannot read bag {path}: {exc.strerror or exc}") from exc
    metadata, attachments = found
    if not metadata and not attachments:
        return None
    return Provenance(metadata, attachments)


def _from_summary(f: IO[bytes]) -> tuple[dict[str, str], dict[str, str]] | None:
    try:
        reader = make_reader(f)
        if reader.get_summary() is None:
            return None
        metadata = {k: v for m in reader.iter_metadata() if m.name == RECORD for k, v in m.metadata.items()}
        attachments = {a.name: a.data.decode() for a in reader.iter_attachments() if a.media_type == MEDIA_TYPE}
    except (McapError, ValueError, EOFError, UnicodeDecodeError, struct.error):
        return None
    return metadata, attachments


def _streamed(f: IO[bytes]) -> tuple[dict[str, str], dict[str, str]]:
    metadata: dict[str, str] = {}
    attachments: dict[str, str] = {}
    try:
        for record in StreamReader(f, skip_magic=False).records:
            if isinstance(record, Metadata) and record.name == RECORD:
                metadata.update(record.metadata)
            elif isinstance(record, Attachment) and record.media_type == MEDIA_TYPE:
                attachments[record.name] = record.data.decode(errors="replace")
    except (McapError, ValueError, EOFError, struct.error):
        pass  # cut short: what came before the damage
    return metadata, attachments
