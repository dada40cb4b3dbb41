"""The `dexgrasp` command line."""

from __future__ import annotations

import argparse
import os
import sys

# Headless offscreen rendering unless the user chose a GL backend; must precede any mujoco import.
os.environ.setdefault("MUJOCO_GL", "egl")
# Idle OpenMP threads spin by default; on a shared 2-core machine that made torch ~10x slower. Before torch loads.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

from dexgrasp_client.errors import DexgraspError, InvalidArgument
from services.registry import SERVICES, entry


def _serve(args: argparse.Namespace) -> int:
    from services.common.process import serve

    service = entry(args.service)
    module = service.load()
    serve(module.Settings(), module.build)
    return 0


def _up(args: argparse.Namespace) -> int:
    from .stack import run_up

    names = args.only or list(SERVICES)
    for name in names:
        entry(name)
    return run_up(names)


def _status(args: argparse.Namespace) -> int:
    from .health import probe
    from .stack import service_addresses

    names = args.only or list(SERVICES)
    addresses = service_addresses(names)
    if args.address:
        if len(names) != 1:
            raise InvalidArgument("--address needs exactly one service in --only")
        addresses = {names[0]: (args.address, 0)}
    all_ok = True
    for name, (address, http_port) in addresses.items():
        state = probe(address, args.timeout)
        all_ok &= state == "SERVING"
        print(f"{name:<13} grpc://{address:<22} {state}")
    return 0 if all_ok else 1


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="dexgrasp", description="Language-guided dexterous grasping services")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("serve", help="run one service in the foreground")
    p.add_argument("service", choices=sorted(SERVICES))
    p.set_defaults(func=_serve)

    p = sub.add_parser("up", help="run every service as a local process on loopback; Ctrl-C stops all")
    p.add_argument("--only", nargs="+", metavar="SERVICE", help="start only these services")
    p.set_defaults(func=_up)

    p = sub.add_parser("status", help="health of each service endpoint")
    p.add_argument("--only", nargs="+", metavar="SERVICE", choices=sorted(SERVICES))
    p.add_argument("--address", help="host:port to probe instead of the configured one (with one --only)")
    p.add_argument("--timeout", type=float, default=1.0)
    p.set_defaults(func=_status)

    from . import data_commands, demo, sim_commands, train_command

    sim_commands.register(sub)
    demo.register(sub)
    data_commands.register(sub)
    train_command.register(sub)
    evaluate = sub.add_parser("eval", help="evaluate parts in the emulator under the paper's protocol")
    eval_sub = evaluate.add_subparsers(dest="eval_command", required=True)
    data_commands.register_eval(eval_sub)
    from . import eval_perception, eval_planner

    eval_planner.register(eval_sub)
    eval_perception.register(eval_sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except DexgraspError as exc:
        print(f"dexgrasp {args.command}: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
