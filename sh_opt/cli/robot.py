"""``sh-opt robot``: a simulated robot that runs a hunt against the hunt service.

    sh-opt robot --server URL --token T --hunt ID --policy P [--seed S] [--movement M]
                 [--world FILE] [--wait-verdicts SECONDS] [--json]

It downloads the hunt, samples a true arrangement (``--seed``) from the hunt's instance (or
from ``--world FILE``), drives the policy through a stepping session, uploads a synthetic PNG
as proof for every object it finds and finishes the hunt with the distance travelled. With
``--wait-verdicts`` it then polls the proofs until every one is judged (or the time is up).
The token may also come from the environment variable ``SH_OPT_TOKEN`` (kept out of the
process list).
"""

from __future__ import annotations

import json
import os
import sys
from typing import Any

__all__ = ["add_parser", "run"]


def add_parser(subparsers: Any) -> None:
    p = subparsers.add_parser("robot", help="run a hunt as a simulated robot against a server",
                              description=__doc__.split("\n\n", 1)[0].replace("``", ""))
    p.add_argument("--server", required=True, metavar="URL", help="e.g. http://127.0.0.1:8000")
    p.add_argument("--token", default=None, metavar="T",
                   help="the robot's API token (default: $SH_OPT_TOKEN)")
    p.add_argument("--hunt", required=True, type=int, metavar="ID")
    p.add_argument("--policy", default="proximity", metavar="P",
                   help="a registered policy (default proximity)")
    p.add_argument("--seed", type=int, default=None, metavar="S",
                   help="seed of the sampled true arrangement")
    p.add_argument("--movement", default="direct", choices=["direct", "walk"])
    p.add_argument("--world", default=None, metavar="PATH",
                   help="instance file whose priors the true arrangement is drawn from "
                        "(default: the hunt's own instance)")
    p.add_argument("--wait-verdicts", type=float, default=0.0, metavar="SECONDS",
                   help="poll the proofs until judged, at most this long")
    p.add_argument("--retries", type=int, default=5, metavar="N",
                   help="tries after the first of a download or upload that failed (default 5)")
    p.add_argument("--json", action="store_true", help="print the run as JSON")
    p.set_defaults(run=run)


def run(args: Any) -> int:
    from ..client import Client, ClientError, run_simulated_hunt
    from ..policies import get

    # every purely local argument is checked before anything is sent
    if args.hunt < 1:
        raise ValueError(f"--hunt must be a hunt id (1 or more), got {args.hunt}")
    if args.retries < 0:
        raise ValueError(f"--retries must be >= 0, got {args.retries}")
    if not args.wait_verdicts >= 0:  # also NaN
        raise ValueError(f"--wait-verdicts must be >= 0 seconds, got {args.wait_verdicts}")
    token = args.token or os.environ.get("SH_OPT_TOKEN")
    if not token:
        raise ValueError("give --token or set SH_OPT_TOKEN")
    get(args.policy)  # an unknown policy
    world = None
    if args.world:
        from ..formats import read_instance

        world = read_instance(args.world)
    client = Client(args.server, token, retries=args.retries)  # checks the URL, sends nothing
    try:
        result = run_simulated_hunt(client, args.hunt, args.policy, seed=args.seed,
                                    movement=args.movement, world=world)
        verdicts = None
        if args.wait_verdicts > 0 and result.proofs:
            verdicts = client.wait_verdicts([p["id"] for p in result.proofs],
                                            timeout=args.wait_verdicts)
    except ClientError as exc:
        raise ValueError(str(exc)) from None
    out = result.to_dict()
    if verdicts is not None:
        out["verdicts"] = {str(k): v for k, v in verdicts.items()}
    if args.json:
        print(json.dumps(out, indent=1))
    else:
        print(f"hunt {result.hunt}: policy {result.policy}, travelled {result.travelled:.4g}, "
              f"path {' -> '.join(result.path)}")
        for p in result.proofs:
            state = (verdicts or {}).get(p["id"], p["state"])
            print(f"  proof {p['id']}: {p['object']} at {p['node']} ({state})")
    sys.stdout.flush()
    return 0
