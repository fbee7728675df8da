"""`python -m pipeline doctor`: can this machine reproduce dvc.lock's bytes, and if not, why.

It prints the CPU and the features the pinned level needs, the variables that pin every
CPU-dispatched library (pipeline/core/portable.py) and whether they are in force, the versions
of what computes the bytes beside the ones the reference was recorded with, and (unless
`--no-probes`) the kernel probes run under the pins against that reference
(pipeline/core/kernel_probes.py). Exit 0 when every check passes, 1 otherwise."""

from __future__ import annotations

import os
from dataclasses import dataclass

from pipeline.core import kernel_probes, portable


@dataclass
class Check:
    name: str
    ok: bool
    detail: str


def checks(run_probes: bool = True, echo=print) -> list[Check]:
    cpu = portable.read_cpu()
    out: list[Check] = []
    echo(f"CPU        {cpu.model} ({cpu.arch})")
    have = " ".join(f"{f}{'' if f in cpu.flags else ' (missing)'}" for f in portable.REQUIRED_FLAGS)
    echo(f"features   {have}; avx512f {'yes' if cpu.has_avx512 else 'no'} (not used when pinned)")
    out.append(Check("cpu", not cpu.missing, portable.refusal(cpu) or f"computes at {portable.LEVEL}"))

    echo(f"\npins       {portable.LEVEL}, set by `python -m pipeline` before the libraries load:")
    if portable.unpinned():
        echo(f"           none: {portable.OPT_OUT}=1 is set (outputs are recorded as unpinned)")
    for key, value in portable.PINS.items():
        now = os.environ.get(key)
        state = "in force" if now == value else f"NOT in force (now {now!r})"
        echo(f"           {key}={value}  {state}")
    drift = portable.not_in_force()
    out.append(Check("pins", not drift, "all in force" if not drift else f"not in force: {', '.join(drift)}"))

    ref = kernel_probes.read_reference()
    mine = kernel_probes.versions()
    echo("\nversions   (this machine / the reference recorded with dvc.lock)")
    for key, value in mine.items():
        want = (ref or {}).get("versions", {}).get(key, "—")
        echo(f"           {key:13s} {value:24s} {want}{'' if value == want or ref is None else '  differs'}")
    differ = [k for k, v in mine.items() if ref and ref["versions"].get(k) != v]
    if ref is None:
        out.append(Check("versions", False, f"no reference: {kernel_probes.REFERENCE.name} is missing"))
    else:
        out.append(Check("versions", not differ, "as the reference" if not differ else f"differ: {', '.join(differ)}"))

    if run_probes and ref is not None:
        echo("\nprobes     under the pins, against the reference (each in a fresh process):")
        got = kernel_probes.pinned_probes()
        bad = []
        for name, md5 in got.items():
            want = ref["probes"].get(name)
            echo(f"           {name:16s} {md5}  {'equal' if md5 == want else f'DIFFERS (reference {want})'}")
            if md5 != want:
                bad.append(name)
        out.append(Check("probes", not bad, f"{len(got) - len(bad)}/{len(got)} equal the reference"))
    return out


def run(run_probes: bool = True, echo=print) -> int:
    found = checks(run_probes, echo)
    echo("")
    for c in found:
        echo(f"{'ok  ' if c.ok else 'FAIL'} {c.name:9s} {c.detail}")
    can = all(c.ok for c in found)
    skipped = "" if run_probes else " (probes skipped: run without --no-probes to be sure)"
    echo(
        "\nthis machine "
        + ("can reproduce dvc.lock byte for byte" + skipped if can else "is not expected to reproduce dvc.lock")
    )
    return 0 if can else 1
