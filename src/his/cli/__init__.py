"""The ``his`` command line.

Each sub-command lives in its own module ``his.cli.<name>`` that defines
``register(subparsers)``; the module adds its parser and sets ``func`` to a
callable ``func(args) -> int`` (the exit code).
"""

import argparse
import importlib
import sys

# Sub-command modules, in the order they are listed by ``his --help``.
COMMANDS = ('modes', 'launch', 'bag', 'report')


def build_parser():
    parser = argparse.ArgumentParser(
        prog='his', description='Motion-mode energy method and active HIS tools.')
    sub = parser.add_subparsers(dest='command', required=True, metavar='COMMAND')
    for name in COMMANDS:
        try:
            module = importlib.import_module(f'his.cli.{name}')
        except ModuleNotFoundError as exc:
            if exc.name == f'his.cli.{name}':
                continue  # sub-command not present in this build
            raise
        module.register(sub)
    return parser


def main(argv=None):
    parser = build_parser()
    args = parser.parse_args(argv)
    from his.errors import HisError
    try:
        return int(args.func(args) or 0)
    except HisError as exc:
        print(f'his {args.command}: error: {exc}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == '__main__':
    sys.exit(main())
