"""``harness demos fetch``: download the paper's demonstration files and verify them.

A file is streamed into a hidden temporary file beside its destination while its SHA-256 is
computed; only a complete download of the expected size and checksum is renamed into place.
Anything else (no network, an HTTP error, a cut-off or oversized response, another checksum)
removes the temporary file and raises ``FetchError`` with one line that names the URL and the
problem. A file already present with the right checksum is not downloaded again.
"""

from __future__ import annotations

import contextlib
import hashlib
import http.client
import time
import urllib.error
import urllib.parse
import urllib.request
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from harness.core.files import atomic_output
from harness.core.locks import locked
from harness.demos.errors import FetchError
from harness.demos.naming import file_glob
from harness.demos.sources import DemoSource, resolve_base_url

TIMEOUT_S = 30.0
DEADLINE_S = 600.0
"""the most one file's download may take, however the server trickles (the largest is 4 MB)"""
STORE_WAIT_S = DEADLINE_S + 2 * TIMEOUT_S
"""how long a fetch waits for another process's fetch into the same store (two runs started
together): long enough for that one file's download to finish or fail"""
CHUNK = 1 << 16
SCHEMES = ("http", "https", "file")


@dataclass(frozen=True)
class FetchResult:
    source: DemoSource
    path: Path
    status: str
    """'present' (already there and verified), 'downloaded', 'replaced' (a file of that name
    with another checksum was there), or 'skipped' (another file for the task is installed in
    that folder: ``path``)"""


def sha256_of(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(CHUNK), b""):
            digest.update(block)
    return digest.hexdigest()


def check_base_url(base_url: str) -> None:
    parsed = urllib.parse.urlsplit(base_url)
    if parsed.scheme not in SCHEMES or not (parsed.netloc or parsed.scheme == "file"):
        raise FetchError(f"demo base URL {base_url!r} is not an http(s):// or file:// URL")


def download_verified(url: str, dest: Path, sha256: str, size: int) -> None:
    """Download ``url`` to ``dest`` atomically, keeping it only if it has ``size`` bytes and
    the SHA-256 ``sha256``."""
    digest, received = hashlib.sha256(), 0
    with atomic_output(dest) as out:  # nothing is left behind unless every check passes
        try:
            with urllib.request.urlopen(url, timeout=TIMEOUT_S) as response:
                declared = response.headers.get("Content-Length")
                if declared is not None and declared.isdigit() and int(declared) != size:
                    raise FetchError(f"{url}: the server offers {int(declared)} bytes, expected {size}")
                deadline = time.monotonic() + DEADLINE_S
                while block := response.read1(CHUNK):  # what has arrived: a trickle meets the deadline
                    if time.monotonic() > deadline:
                        raise FetchError(f"download of {url} did not finish within {DEADLINE_S:g} s "
                                         f"({received} of {size} bytes)")
                    received += len(block)
                    if received > size:
                        raise FetchError(f"{url}: the response is longer than the expected {size} bytes")
                    digest.update(block)
                    out.write(block)
        except urllib.error.HTTPError as e:
            raise FetchError(f"cannot download {url}: HTTP {e.code} {e.reason}") from e
        except urllib.error.URLError as e:
            raise FetchError(f"cannot reach {url}: {e.reason}") from e
        except http.client.IncompleteRead as e:
            raise FetchError(f"download of {url} was cut off after {received + len(e.partial)} "
                             f"of {size} bytes") from e
        except (OSError, http.client.HTTPException) as e:
            raise FetchError(f"download of {url} failed after {received} bytes: {e}") from e
        if received != size:
            raise FetchError(f"download of {url} was cut off after {received} of {size} bytes")
        if digest.hexdigest() != sha256:
            raise FetchError(f"{url}: SHA-256 {digest.hexdigest()} is not the expected {sha256}; "
                             "the file was not kept")


def fetch_source(source: DemoSource, demos_dir: Path, base_url: str | None = None,
                 log: Callable[[str], None] | None = None) -> FetchResult:
    """One paper file into ``demos_dir/<folder>/<upstream name>``, unless already verified, or
    unless the folder holds another file for the task (an imported or generated set, which a
    second file would make ambiguous). Another process fetching into the store is waited for, and
    its file then found present (``log`` is told that it waits)."""
    with locked(demos_dir, "demos store", wait_s=STORE_WAIT_S, on_wait=log):
        return _fetch_source(source, Path(demos_dir), base_url)


def _fetch_source(source: DemoSource, demos_dir: Path, base_url: str | None) -> FetchResult:
    folder = demos_dir / source.folder
    dest = folder / source.filename
    existed = dest.is_file()
    if existed and sha256_of(dest) == source.sha256:
        return FetchResult(source, dest, "present")
    others = [p for p in sorted(folder.glob(file_glob(source.family)))
              if p != dest]
    if others:
        return FetchResult(source, others[0], "skipped")
    base = resolve_base_url(base_url)
    check_base_url(base)
    created = not folder.exists()
    try:
        download_verified(source.url(base), dest, source.sha256, source.size)
    except BaseException:
        if created:  # a failed fetch leaves no empty set folder behind
            with contextlib.suppress(OSError):
                folder.rmdir()
        raise
    return FetchResult(source, dest, "replaced" if existed else "downloaded")


def fetch_sources(sources: list[DemoSource], demos_dir: Path, base_url: str | None = None,
                  log: Callable[[str], None] | None = None) -> list[FetchResult]:
    """Every source in turn; the first failure stops (files already fetched stay)."""
    results = []
    for source in sources:
        result = fetch_source(source, demos_dir, base_url, log)
        if log is not None:
            note = (f" (another set is installed: {result.path.name}; remove it to fetch the paper's)"
                    if result.status == "skipped" else "")
            log(f"{result.status:<10} {source.folder}/{source.filename}{note}")
        results.append(result)
    return results
