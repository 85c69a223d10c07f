"""Regenerate the site's images of the note's figures, ``docs/img/figures/figNN.png``.

Run from anywhere: ``python docs/img/make_figures.py`` (about 40 s with the
numpy backend).  It draws every figure of :data:`e2esus.figures.FIGURES`
with :func:`e2esus.figures.build_figures`, exactly as ``e2esus figures``
does, at a lower resolution, and stores each as a 128-colour palette PNG so
that the 25 images stay well under 2 MB together.  ``e2esus figures --out
DIR`` makes the full-resolution ones and their ``index.html``.
"""

from __future__ import annotations

import argparse
import pathlib
import tempfile

from PIL import Image

from e2esus.figures import build_figures

HERE = pathlib.Path(__file__).resolve().parent


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(HERE / "figures"), help="output directory (default: docs/img/figures)")
    ap.add_argument("--backend", default="numpy", help="sweep backend (default numpy: nothing to compile)")
    ap.add_argument("--dpi", type=int, default=80, help="resolution (default 80)")
    ap.add_argument("--colors", type=int, default=128, help="palette size of the stored PNGs (default 128)")
    ap.add_argument("--only", action="append", metavar="N", help="figure number (repeatable; default all)")
    args = ap.parse_args(argv)
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    total = 0
    with tempfile.TemporaryDirectory() as tmp:
        for number, path, _caption in build_figures(tmp, only=args.only, backend=args.backend, dpi=args.dpi):
            if path is None:
                print(f"Fig. {number}: skipped")
                continue
            target = out / pathlib.Path(path).name
            with Image.open(path) as im:
                im.convert("RGB").quantize(colors=args.colors, method=Image.Quantize.MEDIANCUT).save(
                    target, optimize=True)
            size = target.stat().st_size
            total += size
            print(f"Fig. {number}: {target} ({size / 1024:.0f} KiB)")
    print(f"total {total / 1024:.0f} KiB")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
