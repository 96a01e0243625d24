"""Write the README's notebook figures, notebooks/figures/<notebook>.png, from the saved
outputs of the notebooks (run it after executing a notebook at its full size).

    python notebooks/export_figures.py
"""

import base64
import json
from pathlib import Path

HERE = Path(__file__).resolve().parent
#: notebook -> which of its saved figures (0: the first) the README shows
FIGURES = {
    "seed_riser": 2,
    "sensitivity": 3,
    "reynolds_sweep": 0,
    "calibration": 1,
    "viv_sensitivity": 0,
}


def main() -> int:
    (HERE / "figures").mkdir(exist_ok=True)
    for name, k in FIGURES.items():
        path = HERE / f"{name}.ipynb"
        if not path.exists():
            continue
        cells = json.loads(path.read_text())["cells"]
        images = [
            o["data"]["image/png"]
            for c in cells
            if c["cell_type"] == "code"
            for o in c.get("outputs", [])
            if "image/png" in o.get("data", {})
        ]
        if k >= len(images):
            print(f"{path.name}: no saved figure {k} (execute it first)")
            continue
        png = images[k]
        png = "".join(png) if isinstance(png, list) else png
        out = HERE / "figures" / f"{name}.png"
        out.write_bytes(base64.b64decode(png))
        print(f"wrote {out.relative_to(HERE.parent)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
