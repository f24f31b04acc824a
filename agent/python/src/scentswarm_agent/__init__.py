"""A scentswarm agent in Python (PROTOCOL.md): drives one vehicle of a run
over Zenoh with the exact or fuzzy controller, or a function of your own::

    from scentswarm_agent import Options, run

    def bolder(record):
        k = 2 * record.params.k_m_s
        def control(m):              # m.goal_bearing (rad), m.contact: (r, alpha) or None
            ...
            return u1, u2            # wheel speeds, m/s
        return control

    run(bolder, Options(run="demo", id=5))
"""

__version__ = "0.1.0"

from .agent import Options, built_in, run  # noqa: E402
from .controllers import Exact, Fuzzy, Measurement, Params  # noqa: E402
from .spawn import SpawnRecord  # noqa: E402

__all__ = ["Exact", "Fuzzy", "Measurement", "Options", "Params", "SpawnRecord", "built_in", "run", "__version__"]
