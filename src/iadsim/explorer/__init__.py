"""Interactive stability maps in one self-contained HTML file (Plotly embedded).

:func:`write_dataset_report` is ``iadsim report OUT.nc -o DIR``; the reproduction report
(:mod:`iadsim.reproduce`) embeds the same explorers beside its static figures.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from iadsim.explorer import page
from iadsim.explorer.payload import map_payload, slices
from iadsim.sweep.dataset import read

#: The page ``iadsim report`` writes into DIR.
REPORT_NAME = "report.html"


def _counts(dataset, name) -> str:
    if name not in dataset:
        return ""
    names, counts = np.unique(np.asarray(dataset[name].values).astype(str), return_counts=True)
    return ", ".join(f"{n or '(none)'} {c}" for n, c in zip(names, counts, strict=True))


def dataset_page(dataset, title: str | None = None) -> str:
    """The interactive page of a sweep dataset: one map per combination of the dimensions
    other than the two drawn."""
    title = title or dataset.attrs.get("title", "iadsim sweep")
    payloads, maps = {}, []
    for k, (suffix, selection) in enumerate(slices(dataset)):
        key = f"map{k}"
        payloads[key] = map_payload(dataset, suffix or title, selection)
        colour = "regime" if dataset.attrs.get("case") == "free-flight" else "b_fit"
        maps.append((f"explore-{key}", key, colour))
    paragraphs = [f"{int(np.prod(list(dataset['status'].shape)))} cases" if "status" in dataset
                  else "linear map (no integration)"]
    for name in ("status", "regime", "termination"):
        if name in dataset:
            paragraphs.append(f"{name}: {_counts(dataset, name)}")
    spec = str(dataset.attrs.get("spec_toml", ""))
    if spec:
        paragraphs.append("The sweep's spec is listed below the maps.")
    return page.standalone(title, paragraphs, maps, payloads, preformatted=spec)


def write_dataset_report(dataset_path: Path | str, directory: Path | str) -> Path:
    """Write ``DIR/report.html`` for the sweep in ``dataset_path``; returns its path."""
    directory = Path(directory)
    dataset = read(dataset_path)
    directory.mkdir(parents=True, exist_ok=True)
    path = directory / REPORT_NAME
    path.write_text(dataset_page(dataset, f"iadsim sweep: {Path(dataset_path).name}"))
    return path


__all__ = ["REPORT_NAME", "dataset_page", "map_payload", "write_dataset_report"]
