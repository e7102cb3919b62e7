"""Check dmgrasp's predictions in the MuJoCo physics engine.

MuJoCo compiles the same hand from the file dmgrasp reads and holds the same object with
elliptic friction cones.  At the analysed grasp, ``mj_forward`` at rest is compared with the
direct solve of the grasp dynamics for random torque inputs of the optimal internal force:
object accelerations, contact forces, and which inputs stick or slip.  (The command
``dmgrasp validate`` also rolls out the bundled trajectories.)  Writes validation.json.
"""

import json
import sys
import tempfile
from pathlib import Path

from planner.validate.validation import validate

out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(tempfile.mkdtemp(prefix="dmgrasp-"))
out.mkdir(parents=True, exist_ok=True)
res = validate("paper-2f", samples=40, gravity="down", rollout=False, seed=1)
(out / "validation.json").write_text(json.dumps(res.to_dict(), indent=1))
print(f"search status: {res.search_status}")
print(f"samples: {res.samples}")
print(f"sticking: {res.sticking}")
print(f"largest acceleration error (relative): {res.max_accel_error:.3e}")
print(f"largest contact-force error (relative): {res.max_force_error:.3e}")
print(f"stick/slip agreement: {res.classification_agreement:.3f}")
print(f"mujoco: {res.mujoco_version}")
print(f"file: {out / 'validation.json'}")
