"""The generated `dany` LCM types (lcm-gen at build time, build/lcm_types/python) and the field
facts the map files are checked against: type, array length, unit, index constants.

The units are read from the `.lcm` sources (lcm_types/dany/), where every field is preceded by
a `// [unit] description` comment; the generated classes give the structure."""

from __future__ import annotations

import importlib
import os
import re
import struct
import sys
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from types import ModuleType
from typing import Any

from orchestrator.errors import DanyError

ROOT = Path(__file__).resolve().parents[2]
SOURCES = ROOT / "lcm_types" / "dany"
PACKAGE = "dany"

INTEGER_TYPES = ("int8_t", "int16_t", "int32_t", "int64_t", "byte")
REAL_TYPES = ("double", "float")


def build_dir() -> Path:
    return Path(os.environ.get("DANY_BUILD_DIR", ROOT / "build"))


def python_dir() -> Path:
    return build_dir() / "lcm_types" / "python"


@cache
def package() -> ModuleType:
    """The generated Python package `dany` (its types as attributes)."""
    path = python_dir()
    if not (path / PACKAGE / "__init__.py").is_file():
        raise DanyError(f"the generated LCM types are missing in {path} (run `make build` first)")
    if str(path) not in sys.path:
        sys.path.insert(0, str(path))
    return importlib.import_module(PACKAGE)


def type_names() -> list[str]:
    return sorted(p.stem for p in SOURCES.glob("*.lcm"))


@dataclass(frozen=True)
class Field:
    name: str
    lcm_type: str  # "double", "int32_t", "boolean", "string", ...
    length: int | None  # array length, None for a scalar
    unit: str | None  # None: no unit ("[]")

    @property
    def kind(self) -> str | None:
        """The FMI base type it carries: Real, Integer, Boolean, or None (string, nested)."""
        if self.lcm_type in REAL_TYPES:
            return "Real"
        if self.lcm_type in INTEGER_TYPES:
            return "Integer"
        if self.lcm_type == "boolean":
            return "Boolean"
        return None


@dataclass(frozen=True)
class MessageType:
    name: str  # "zmp_t"
    cls: Any  # the generated class
    fields: dict[str, Field]
    constants: dict[str, int | float]

    @property
    def fingerprint(self) -> bytes:
        return self.cls._get_packed_fingerprint()

    def decode(self, data: bytes) -> Any:
        """`data` as a message of this type. ValueError unless it is exactly one: another type's
        fingerprint, a byte missing or left over, a field no encoder writes (a boolean byte not 0 or
        1, a string that is not UTF-8 or lacks its terminating NUL). The generated `cls.decode`
        alone misses a truncation inside a trailing string (it returns the shorter string) and
        ignores trailing bytes; this re-encodes the message and compares."""
        data = bytes(data)
        if data[:8] != self.fingerprint:
            raise ValueError(f"not a {PACKAGE}.{self.name}: fingerprint {data[:8].hex()}, "
                             f"expected {self.fingerprint.hex()}")
        try:
            message = self.cls.decode(data)
        except struct.error as e:
            raise ValueError(f"{PACKAGE}.{self.name}: truncated message ({len(data)} bytes)") from e
        if message.encode() != data:
            raise ValueError(f"{PACKAGE}.{self.name}: malformed message ({len(data)} bytes: truncated, "
                             "trailing bytes or a field value no encoder writes)")
        return message


_FIELD = re.compile(r"^\s*([A-Za-z_][\w.]*)\s+([A-Za-z_]\w*)\s*(?:\[\s*(\d+)\s*\])?\s*;")
_UNIT = re.compile(r"^\s*//\s*\[([^\]]*)\]")


def _units(name: str) -> dict[str, str | None]:
    """Field name -> unit, from the `// [unit]` comment line above each field in the source."""
    units: dict[str, str | None] = {}
    pending: str | None = None
    for line in (SOURCES / f"{name}.lcm").read_text(encoding="utf-8").splitlines():
        m = _UNIT.match(line)
        if m:
            pending = m.group(1).strip() or None
            continue
        m = _FIELD.match(line)
        if m and m.group(1) != "const" and m.group(1) != "package":
            units[m.group(2)] = pending
        if line.strip() and not line.strip().startswith("//"):
            pending = None
    return units


@cache
def message_type(name: str) -> MessageType:
    """The type `name` (with or without the `dany.` prefix). DanyError if there is none."""
    short = name.removeprefix(f"{PACKAGE}.")
    if short not in type_names():
        from orchestrator.scenario import suggestion

        raise DanyError(f"unknown message type '{name}'{suggestion(short, type_names())}")
    cls = getattr(package(), short)
    units = _units(short)
    fields = {}
    for fname, tname, dims in zip(cls.__slots__, cls.__typenames__, cls.__dimensions__, strict=True):
        length = int(dims[0]) if dims else None
        fields[fname] = Field(fname, tname, length, units.get(fname))
    constants = {k: v for k, v in vars(cls).items()
                 if k.isupper() and isinstance(v, int | float) and not isinstance(v, bool)}
    return MessageType(short, cls, fields, constants)


@cache
def by_fingerprint() -> dict[bytes, MessageType]:
    """Every dany type by its 8-byte packed fingerprint (the first 8 bytes of a message)."""
    return {t.fingerprint: t for t in map(message_type, type_names())}
