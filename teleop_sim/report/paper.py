"""The Incremental3D paper's published figures (``../shared/DESIGN.md``), for side-by-side display.

They were measured on an RTX 3070 on SG-FRONT / 3D-FRONT rooms: other data and other hardware than
this project's synthetic rooms on a CPU. Reports print them in separate, labelled rows and never
mix them into our own tables. Ranges are kept as text; NaN where the paper gives no number.
"""

from __future__ import annotations

import math

NAN = math.nan

#: method -> figures as the paper gives them (runtime as text: a range over room categories).
PAPER: dict[str, dict] = {
    "incremental3d": {"s/update": "0.022-0.029 (38 Hz)", "E_pos cm": 3.45, "E_size cm": 2.40, "E_ang deg": 1.70,
                      "CD m": 0.068, "F-score": 0.55},
    "baseline1": {"s/update": "0.079-0.116", "E_pos cm": 9.45, "E_size cm": 5.95, "E_ang deg": 4.55,
                  "CD m": NAN, "F-score": NAN},
    "baseline2": {"s/update": "0.021-0.028", "E_pos cm": NAN, "E_size cm": NAN, "E_ang deg": NAN,
                  "CD m": NAN, "F-score": NAN},
}
#: Not reproduced here: CommonScenes (diffusion) takes over 20 s per scene in the paper.
PAPER_NOTES = ("CommonScenes (full diffusion regeneration) takes over 20 s per update in the paper; "
               "it is not reproduced here.")
PAPER_HARDWARE = "NVIDIA RTX 3070 GPU, SG-FRONT (3D-FRONT) rooms"
