"""Where one Verlet step and its vector-Jacobian product spend their time, by source line.

Runs :func:`timing.step_loops` (one step, and one step's VJP w.r.t. the carry and the CD,
CL and CM tables, each chained in a ``fori_loop``) under ``jax.profiler.trace``, then
charges each XLA kernel's time to the innermost vivjax (or interpax) source line of the
operation at the root of the kernel, read from the stack frames that the optimised HLO
text carries (jaxlib 0.10). A fused kernel holds more than its root, so a line's share
is approximate; the profiler also inflates small kernels, so compare shares, not
microseconds, with the timings of ``run_all.py`` (``gradient_floor``).

    python experiments/bench/profile_step_vjp.py [--segments 100] [--out FILE.json]

Prints the kernels per step and the time by file and function, then by line, each
split into the forward ("fwd": the primal, including the VJP's recomputation) and the
backward ("bwd": transposes) part, and writes them to ``--out``.
"""

from __future__ import annotations

import argparse
import collections
import glob
import gzip
import json
import re
import tempfile

import jax

jax.config.update("jax_enable_x64", True)

import timing  # noqa: E402

_SKIP = ("ThunkExecutor", "while", "$", "Pjit", "CommonPjRt", "end: ")  # not kernels
_TABLES = ("FileNames", "FunctionNames", "FileLocations", "StackFrames")


def _kernel_times(fn, args, repeats):
    """Per-step time (us) and count of each kernel name seen by the profiler."""
    with tempfile.TemporaryDirectory() as d:
        with jax.profiler.trace(d):
            jax.block_until_ready(fn(*args))
        path = glob.glob(f"{d}/**/*.trace.json.gz", recursive=True)[0]
        events = json.load(gzip.open(path))["traceEvents"]
    agg = collections.defaultdict(lambda: [0.0, 0])
    for e in events:
        if e.get("ph") == "X" and "dur" in e and not e["name"].startswith(_SKIP):
            agg[e["name"]][0] += e["dur"] / repeats
            agg[e["name"]][1] += 1 / repeats
    return agg


def _source_of_kernels(hlo: str):
    """Kernel name -> ("fwd" or "bwd", "file:function:line") from the HLO's stack frames."""
    tables = {t: {} for t in _TABLES}
    section = None
    for line in hlo.splitlines():
        s = line.strip()
        if s in _TABLES:
            section = s
            continue
        if section is None or not s:
            continue
        if not re.match(r"^\d+ ", s):
            section = None
            continue
        key, rest = s.split(" ", 1)
        if section in ("FileNames", "FunctionNames"):
            tables[section][int(key)] = rest.strip('"')
        else:
            tables[section][int(key)] = {k: int(v) for k, v in re.findall(r"(\w+)=(\d+)", rest)}
    files, funcs = tables["FileNames"], tables["FunctionNames"]
    locs, frames = tables["FileLocations"], tables["StackFrames"]

    def where(frame):
        while frame in frames:
            loc = locs[frames[frame]["file_location_id"]]
            name = files[loc["file_name_id"]]
            if "/vivjax/" in name or "interpax" in name:
                return f"{name.split('/')[-1]}:{funcs[loc['function_name_id']]}:{loc['line']}"
            # the text gives the parent's id plus one (0: none); inferred, not documented:
            # frame 1 would otherwise be its own parent
            frame = frames[frame]["parent_frame_id"] - 1
        return "(outside vivjax)"

    # each computation's ROOT metadata, for kernels whose own line carries none (a fusion
    # wrapping a single reduce-window points to it through calls=)
    roots, computation = {}, None
    for line in hlo.splitlines():
        m = re.match(r"^\s*(?:ENTRY )?%([\w.\-]+) .*\{\s*$", line)
        if m:
            computation = m.group(1)
        elif computation and line.strip().startswith("ROOT "):
            roots[computation] = line
    meta = r'metadata=\{op_name="([^"]*)"(?: stack_frame_id=(\d+))?'
    out = {}
    for line in hlo.splitlines():
        m = re.match(r"^\s*(?:ROOT )?%([\w.\-]+) = \S+ (\w[\w\-]*)\(", line)
        if not m:
            continue
        name, opcode = m.groups()
        found = re.search(meta, line)
        called = re.search(r"calls=%([\w.\-]+)", line)
        if not found and called and called.group(1) in roots:
            found = re.search(meta, roots[called.group(1)])
        if found:
            part = "bwd" if "transpose" in found.group(1) else "fwd"
            out[name] = (part, where(int(found.group(2) or 0)))
        else:
            out[name] = ("-", f"({opcode})")
    return out


def profile(fn, args, repeats):
    """Kernels per step and the per-step time by (part, file:function) and (part, line)."""
    jax.block_until_ready(fn(*args))
    times = _kernel_times(fn, args, repeats)
    source = _source_of_kernels(fn.lower(*args).compile().as_text())
    by_function, by_line = collections.Counter(), collections.Counter()
    for name, (us, _) in times.items():
        part, line = source.get(name, ("?", "(no metadata)"))
        by_line[f"{part} {line}"] += us
        by_function[f"{part} {line.rsplit(':', 1)[0]}"] += us
    return dict(kernels_per_step=sum(c for _, c in times.values()),
                profiled_us_per_step=sum(us for us, _ in times.values()),
                by_function=dict(by_function.most_common()),
                by_line=dict(by_line.most_common()))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--segments", type=int, default=100)
    ap.add_argument("--repeats", type=int, default=200)
    ap.add_argument("--top", type=int, default=25)
    ap.add_argument("--out", default=None)
    a = ap.parse_args()
    forward, products, p0, c0 = timing.step_loops(a.segments, repeats=a.repeats)
    result = dict(segments=a.segments, jax=jax.__version__)
    for label, fn in (("step", forward), ("step_vjp", products)):
        r = profile(fn, (p0, c0), a.repeats)
        result[label] = r
        total = r["profiled_us_per_step"]
        print(f"\n{label}: {r['kernels_per_step']:.0f} kernels per step, "
              f"{total:.0f} us per step under the profiler")
        for title, table in (("by function", r["by_function"]), ("by line", r["by_line"])):
            print(f"  {title}:")
            for key, us in list(table.items())[: a.top]:
                print(f"    {100 * us / total:5.1f} %  {key}")
    if a.out:
        with open(a.out, "w") as f:
            json.dump(result, f, indent=1)


if __name__ == "__main__":
    main()
