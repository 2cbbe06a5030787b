"""``his launch STACK.yaml``: run a stack of nodes (a stand-in for ``ros2 launch``)."""


def _launch(args):
    from his.launch import load_stack, run_stack
    stack = load_stack(args.stack)
    overrides = args.set
    if args.host:
        from his.launch import apply_overrides
        from his.launch.hosts import for_host
        # checked against the whole installation, so one command line serves every host
        stack, overrides = for_host(apply_overrides(stack, args.set), args.host), None
    if args.no_containers:
        from his.launch.containers import without_containers
        stack = without_containers(stack)
    if args.view:
        from his.launch.view import with_view
        stack = with_view(stack, host=args.view_host, port=args.view_port)
    return run_stack(stack, overrides=overrides, dry_run=args.dry_run)


def add_view_options(parser):
    """``--view-host`` and ``--view-port`` (shared by ``his launch`` and ``his view``)."""
    parser.add_argument('--view-host', default='127.0.0.1', metavar='HOST',
                        help='address the live view binds to (default 127.0.0.1)')
    parser.add_argument('--view-port', type=int, default=8765, metavar='PORT',
                        help='port of the live view (default 8765; 0 = pick a free one)')


def register(subparsers):
    """Add the ``launch`` command to the ``his`` parser."""
    parser = subparsers.add_parser(
        'launch', help='run the nodes of a stack description (YAML)',
        description='Start the nodes of STACK.yaml in order, prefix their output with '
                    '[name], stop them in order on Ctrl-C or when the ends_stack nodes are '
                    'done. Exit 0 if every node exited cleanly, 1 if not, 2 on a bad stack.')
    parser.add_argument('stack', help='stack description (YAML)')
    parser.add_argument(
        '--set', action='append', default=[], metavar='NODE.PARAM=VALUE',
        help='override a node parameter (passed as -p PARAM:=VALUE; NODE.PARAM:=VALUE works '
             'too); the value is checked as YAML, and the node refuses a name it does not '
             'declare; repeatable')
    parser.add_argument('--host', metavar='NAME',
                        help="start only the nodes the stack file's hosts: mapping puts on "
                             'host NAME (docs/deployment.md); --set may name nodes of any host')
    parser.add_argument('--dry-run', action='store_true',
                        help='print the command lines and exit')
    parser.add_argument('--no-containers', action='store_true',
                        help="run every node in a process of its own, ignoring the nodes' "
                             'container: keys (docs/realtime.md)')
    parser.add_argument('--view', action='store_true',
                        help='add the Foxglove live view (his_ros/live_view_node, node name '
                             'live_view; docs/live-view.md)')
    add_view_options(parser)
    parser.set_defaults(func=_launch)
