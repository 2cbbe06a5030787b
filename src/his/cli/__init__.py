"""The ``his`` command line.

Each sub-command lives in its own module ``his.cli.<name>`` that defines
``register(subparsers)``; the module adds its parser and sets ``func`` to a
callable ``func(args) -> int`` (the exit code).
"""

import argparse
import importlib
import sys

# Sub-command modules listed first by ``his --help``; any other module of this package
# that defines ``register`` follows in alphabetical order.
FIRST = ('modes', 'launch', 'bag', 'demo_report')


def command_modules():
    """Names of the sub-command modules of this package, in ``--help`` order."""
    import pkgutil
    found = sorted(m.name for m in pkgutil.iter_modules(__path__) if not m.name.startswith('_'))
    return [n for n in FIRST if n in found] + [n for n in found if n not in FIRST]


def build_parser():
    parser = argparse.ArgumentParser(
        prog='his', description='Motion-mode energy method and active HIS tools.')
    sub = parser.add_subparsers(dest='command', required=True, metavar='COMMAND')
    for name in command_modules():
        module = importlib.import_module(f'his.cli.{name}')
        if hasattr(module, 'register'):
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
    except BrokenPipeError:
        # the reader of our stdout went away (``his ... | head``): not an error of ours
        import os
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141


if __name__ == '__main__':
    sys.exit(main())
