"""Where the paper's demonstration files come from, and what they must hash to.

Each file is fetched from its public repository as ``<base URL>/<owner>/<repo>/<branch>/<path>``
(GitHub's raw-file layout; a mirror keeps the same paths) and is kept only if its SHA-256 is
the one listed here, so the branch is never trusted. Folders in the demos directory:

- ``opolo_expert/``: illidanlab/opolo-code, ``opolo-baselines/expert_logs/`` (``--demos expert``)
- ``sail_imperfect/``: illidanlab/SAIL, ``teacher_dataset/`` (``--demos imperfect``). SAIL has
  no Ant file; the Ant imperfect set (score 1200) is the one in OPOLO's ``expert_logs/``.
- ``authors_mix/``: ccclll777/A-SILfD, ``expert_dataset/mix/`` (the paper authors' own mixed
  files, fetched only on request; ``--demos mixed`` is built from the two sets above)
"""

from __future__ import annotations

import os
from dataclasses import dataclass

from harness.demos.naming import FOLDERS, PAPER_QUALITIES, file_name

DEFAULT_BASE_URL = "https://raw.githubusercontent.com"
BASE_URL_ENV = "HARNESS_DEMOS_URL"

_OPOLO = ("illidanlab/opolo-code", "main", "opolo-baselines/expert_logs")
_SAIL = ("illidanlab/SAIL", "main", "teacher_dataset")
_AUTHORS = ("ccclll777/A-SILfD", "main", "expert_dataset/mix")


@dataclass(frozen=True)
class DemoSource:
    quality: str
    """expert, imperfect or authors_mix"""
    family: str
    """task family (Hopper, ...), as in the file name"""
    filename: str
    sha256: str
    size: int
    """bytes; a download of another size is refused"""
    repo: str
    branch: str
    directory: str

    @property
    def folder(self) -> str:
        """the folder of the demos directory the file goes into"""
        return FOLDERS[self.quality]

    @property
    def upstream_path(self) -> str:
        """the path under the base URL"""
        return f"{self.repo}/{self.branch}/{self.directory}/{self.filename}"

    def url(self, base_url: str | None = None) -> str:
        return f"{resolve_base_url(base_url).rstrip('/')}/{self.upstream_path}"


def _file(quality: str, family: str, score: int, size: int, where: tuple[str, str, str], sha256: str) -> DemoSource:
    return DemoSource(quality, family, file_name(family, score, 4), sha256, size, *where)


SOURCES: tuple[DemoSource, ...] = (
    _file("expert", "Ant", 4600, 2132771, _OPOLO,
          "3b37e1df246e84889b3dc6f46ad5ca8be18827c355f8c5dfbaa1c684ff229a4b"),
    _file("expert", "HalfCheetah", 6000, 885019, _OPOLO,
          "1fb2e24d71f63fb3b911b05ac42f025476b0f06c1ec84ed00a1265a2260b1d15"),
    _file("expert", "Hopper", 3500, 645019, _OPOLO,
          "fed615415c632309433afcb4a9d583f7823680860bfa1a719b6c1ae8776e4688"),
    _file("expert", "Walker2d", 3500, 880157, _OPOLO,
          "bafcf602799f8a59afa6a5fe5fa2d9922a0458eb057ab8aeda321c3220f14808"),
    _file("imperfect", "Ant", 1200, 3925019, _OPOLO,
          "3d7a953724764ce19434cc257c48052fe57f6d0b66ee45b8b0895b6e81b1b953"),
    _file("imperfect", "HalfCheetah", 5600, 596771, _SAIL,
          "87bbece77411862bb9181892e4770a6d896d7791fdac90c36f274680b4e854d3"),
    _file("imperfect", "Hopper", 1500, 261030, _SAIL,
          "0ffb6004a14f4b80fcdf4f025f821e96ce0974bef58f59749e99dd2d29662565"),
    _file("imperfect", "Walker2d", 1500, 367433, _SAIL,
          "ae2f32d4d9b99b578559f78f6e060a1b84ade13227ffe9f26204557102583b09"),
    _file("authors_mix", "Ant", 3000, 3931011, _AUTHORS,
          "71415eb58c31c4efbfabe51e6827344f11aa45b6e288177e3eb4a3f70d892eb6"),
    _file("authors_mix", "HalfCheetah", 5800, 891011, _AUTHORS,
          "ef7263e807c17af85ec2b6e453bcbaaa24ef33217165b27c93100e38d8e1ab53"),
    _file("authors_mix", "Hopper", 2000, 459129, _AUTHORS,
          "fb16d6ac7a2aaf77f9797486eae9d064bb7b802dd2615a629d2433a54b3de99f"),
    _file("authors_mix", "Walker2d", 3000, 632961, _AUTHORS,
          "8dbe4e65008d77c4888b04deff0966a4a970453c2b8168f45c86e263139344e0"),
)

KNOWN_SHA256: dict[str, DemoSource] = {s.sha256: s for s in SOURCES}


def resolve_base_url(base_url: str | None = None) -> str:
    """``base_url``, else ``$HARNESS_DEMOS_URL``, else GitHub's raw-file host."""
    return base_url or os.environ.get(BASE_URL_ENV) or DEFAULT_BASE_URL


def select_sources(families: list[str] | None = None, qualities: tuple[str, ...] = PAPER_QUALITIES) -> list[DemoSource]:
    return [s for s in SOURCES
            if s.quality in qualities and (families is None or s.family in families)]


def paper_source(quality: str, family: str) -> DemoSource | None:
    """The paper's file for a demo set, or None for a set the paper does not have."""
    matches = select_sources([family], (quality,)) if quality in FOLDERS else []
    return matches[0] if matches else None
