"""Shared pieces of the FMU test fixtures: unzipping a built FMU once per module, and handing
out instances that are freed when the test ends."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Protocol, TypeVar

import pytest
from fmpy import extract


class _HasFmu(Protocol):
    fmu: object


T = TypeVar("T", bound=_HasFmu)


def unzip_fmu(path: Path, tmp_path_factory: pytest.TempPathFactory) -> str:
    """The FMU's folder, unzipped into a temporary directory (fails clearly when not built)."""
    if not path.exists():
        pytest.fail(f"{path} is missing: run `make build` first")
    return extract(str(path), unzipdir=str(tmp_path_factory.mktemp(path.stem)))


def freed_instances(make: Callable[[], T]) -> Iterator[Callable[[], T]]:
    """For a fixture: yields a factory of instances, and frees every one made afterwards."""
    made: list[T] = []

    def new() -> T:
        made.append(make())
        return made[-1]

    yield new
    for instance in made:
        instance.fmu.freeInstance()  # type: ignore[attr-defined]
