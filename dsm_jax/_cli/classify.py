"""`dsm-jax classify`: soft/hard classification and validity range, as JSON."""

import json

from .._errors import ConfigError
from .common import scenario


def run(args) -> int:
    from .._physics.classify import classify

    sc = scenario(args)
    velocities = [sc.velocity] if args.velocity is None else args.velocity
    for v in velocities:
        if not v > 0:
            raise ConfigError(f"--velocity = {v!r}: must be > 0 m/s")
    results = [classify(sc.model, sc.classification, v).as_dict() for v in velocities]
    print(json.dumps(results[0] if len(results) == 1 else results, indent=2))
    return 0
