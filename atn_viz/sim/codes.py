"""How an integration leg stopped, and the state limits beyond which a run has diverged.

Shared by the reference runner and the compiled engine (which compiles them as constants).
"""

from __future__ import annotations

#: how a leg stopped
FINISHED, EVENT, FAILED = 0, 1, -1
#: which event stopped it (``EVENT``): divergence, the stretch's upper or lower end
DIVERGED, UPPER, LOWER = 0, 1, 2
#: a state beyond these is "diverged"
MAX_SPEED_MPS = 1000.0
MAX_TILT_RATE_RADPS = 200.0
