"""``dmgrasp models``: the bundled hand models and the example hands."""

from __future__ import annotations

NAME = "models"
HELP = "list the bundled hand models"
PARENTS: tuple[str, ...] = ()


def add_arguments(s) -> None:
    """No flags."""


def run(args) -> int:
    from planner.model.hand import bundled_models, example_models
    from planner.model.spec import load_spec

    examples = example_models()
    width = max(map(len, [*bundled_models(), *examples]))

    def show(label, spec):
        objs = ", ".join(["default"] + list(spec.objects))
        contacts = sorted({str(f.contact) for f in spec.fingers})
        print(f"{label:{width}s} {'planar ' if spec.planar else 'spatial'} "
              f"{len(spec.fingers)} fingers, {spec.n_joints:2d} joints; {spec.object.shape}; "
              f"contacts {', '.join(contacts)}; objects: {objs}"
              f"\n{'':{width}s} {spec.description}")

    for name, path in bundled_models().items():
        show(name, load_spec(path))
    if examples:
        print("\nexample hands (models/examples/, --hand NAME works for them too):")
        for name, path in examples.items():
            show(name, load_spec(path))
    return 0
