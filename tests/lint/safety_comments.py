"""Lint: every `unsafe` block and `unsafe impl` in the Rust sources has a `// SAFETY:` comment on the
same line or in the comment lines just above it (rustdoc `# Safety` sections document `unsafe fn`s;
clippy's `undocumented_unsafe_blocks` is not stable-configurable per workspace here).

    python tests/lint/safety_comments.py [DIR...]   (default: the workspace, without target/, .venv/, build/)

Exit status 1 and one line per offender when a comment is missing."""

from __future__ import annotations

import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
EXCLUDE = {"target", ".venv", "build", ".git"}
UNSAFE = re.compile(r"\bunsafe\s*(\{|impl\b)")


def offenders(path: Path) -> list[str]:
    lines = path.read_text(encoding="utf-8").splitlines()
    out = []
    for i, line in enumerate(lines):
        code = line.split("//", 1)[0]
        if not UNSAFE.search(code):
            continue
        if "SAFETY:" in line:
            continue
        # walk up through the contiguous comment / attribute / open-statement lines above
        j, found = i - 1, False
        while j >= 0 and i - j <= 12:
            above = lines[j].strip()
            if "SAFETY:" in above:
                found = True
                break
            if above.startswith("//") or above.startswith("#[") or not above.endswith((";", "}", "{")):
                j -= 1
                continue
            break
        if not found:
            out.append(f"{path.relative_to(ROOT)}:{i + 1}: unsafe without a `// SAFETY:` comment: {line.strip()}")
    return out


def main(argv: list[str]) -> int:
    dirs = [Path(a).resolve() for a in argv] or [ROOT]
    bad: list[str] = []
    for d in dirs:
        for p in sorted(d.rglob("*.rs")):
            if EXCLUDE.intersection(p.relative_to(ROOT).parts):
                continue
            bad.extend(offenders(p))
    print("\n".join(bad) if bad else "every unsafe block has a SAFETY comment")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
