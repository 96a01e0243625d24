"""Rerun the example and print the figures the READMEs quote, so they stay those of the code.

    python experiments/scr_3000m/readme_numbers.py [--out /tmp/scr]

Runs ``vivjax run`` on ``riser.toml`` (its statics first) and ``vivjax post`` with
``fatigue.toml``, in the folder ``--out``, and prints
their summaries: the statics block, the dynamics block (outputs, solver steps, maxima), the
critical fatigue location and life, and the fatigue figure ``fatigue_life.png``. Then the
variants ``experiments/scr_3000m/README.md`` quotes: the life from other windows of the
same run, and without the SCF and the corrosion allowance.
"""

import argparse
import subprocess
import sys
import tomllib
from pathlib import Path

HERE = Path(__file__).resolve().parent


def vivjax(*args: str) -> str:
    extra = ["--no-progress"] if args[0] == "run" else []
    p = subprocess.run(
        [sys.executable, "-m", "vivjax.cli", *args, *extra],
        capture_output=True,
        text=True,
        check=True,
    )
    return p.stdout


def fatigue_variant(out: Path, name: str, **changes) -> Path:
    """``fatigue.toml`` with the keys of ``[fatigue]`` in ``changes`` replaced."""
    base = tomllib.loads((HERE / "fatigue.toml").read_text())["fatigue"]
    base.update(changes)

    def value(v):
        if isinstance(v, str):
            return f'"{v}"'
        if isinstance(v, list):
            return "[" + ", ".join(str(x) for x in v) + "]"
        return repr(v)

    path = out / f"fatigue_{name}.toml"
    path.write_text("[fatigue]\n" + "".join(f"{k} = {value(v)}\n" for k, v in base.items()))
    return path


def post(result: Path, fatigue: Path, output: Path, plots: bool = False) -> str:
    args = ["post", str(result), "--fatigue", str(fatigue), "-o", str(output)]
    return vivjax(*args, *([] if plots else ["--no-plots"]))


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--out", default="/tmp/scr")
    out = Path(p.parse_args().out)
    out.mkdir(parents=True, exist_ok=True)
    result = out / "scr_3000m.h5"
    print(vivjax("run", str(HERE / "riser.toml"), "-o", str(result)))
    print(post(result, HERE / "fatigue.toml", out / "scr_3000m.post.h5", plots=True))
    variants = {
        "window 60-180 s": {"window": [60.0, 180.0]},
        "window 120-300 s": {"window": [120.0, 300.0]},
        "window 180-300 s": {"window": [180.0, 300.0]},
        "no SCF, no corrosion allowance": {"scf": 1.0, "corrosion_allowance": 0.0},
    }
    for i, (label, changes) in enumerate(variants.items()):
        cfg = fatigue_variant(out, f"variant{i}", **changes)
        print(f"--- {label}")
        print(post(result, cfg, out / f"scr_3000m.variant{i}.post.h5"))


if __name__ == "__main__":
    main()
