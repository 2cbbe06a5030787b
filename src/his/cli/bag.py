"""``his bag``: inspect and repair rosbag2 bags (MCAP storage) without ros2cli.

Sub-commands: ``info`` (like ``ros2 bag info``) and ``reindex`` (rewrite
metadata.yaml from the storage file, e.g. after a killed recording). Further
verbs (``play``) register in :data:`VERBS`.
"""

import json


def _info(args):
    from his.bag.info import bag_summary, format_summary
    summary = bag_summary(args.bag)
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print(format_summary(summary))
    return 0


def _reindex(args):
    from his.bag.info import reindex
    info = reindex(args.bag)['rosbag2_bagfile_information']
    print(f'{args.bag}: wrote metadata.yaml ({info["message_count"]} messages, '
          f'{len(info["topics_with_message_count"])} topics)')
    return 0


def _add_info(verbs):
    parser = verbs.add_parser('info', help='summarize a bag like ros2 bag info')
    parser.add_argument('bag', help='bag directory or .mcap file')
    parser.add_argument('--json', action='store_true', help='print the summary as JSON')
    parser.set_defaults(func=_info)


def _add_reindex(verbs):
    parser = verbs.add_parser(
        'reindex', help='rewrite metadata.yaml from the storage file (recover a recording)')
    parser.add_argument('bag', help='bag directory')
    parser.set_defaults(func=_reindex)


#: Verb registration functions, in the order ``his bag --help`` lists them.
VERBS = (_add_info, _add_reindex)


def register(subparsers):
    """Add the ``bag`` command and its verbs to the ``his`` parser."""
    parser = subparsers.add_parser('bag', help='inspect and repair rosbag2 (MCAP) bags')
    verbs = parser.add_subparsers(dest='verb', required=True, metavar='VERB')
    for add in VERBS:
        add(verbs)
