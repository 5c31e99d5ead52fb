"""``pdm-sim examples``: list or copy the shipped configs, sweep specs and paper tables."""

from __future__ import annotations

__all__ = ["register"]


def register(sub):
    p = sub.add_parser("examples", help="list the shipped configs and sweep specs, or copy them into a folder")
    p.add_argument("dest", nargs="?", help="copy them here (configs/ and sweeps/ side by side)")
    p.add_argument("--overwrite", action="store_true", help="replace files that differ")
    p.set_defaults(func=cmd_examples)


def cmd_examples(args) -> int:
    from ..io.examples import copy_examples, examples_root, list_examples

    if args.dest is None:
        print(f"# shipped with pdm-sim ({examples_root()}); copy them with: pdm-sim examples DIR")
        for rel in list_examples():
            print(rel)
        return 0
    written = copy_examples(args.dest, overwrite=args.overwrite)
    print(f"copied {len(written)} files into {args.dest} ({len(list_examples()) - len(written)} already there)")
    return 0
