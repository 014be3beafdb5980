"""Sub-commands of the `taxitest` command line; each module has add_parser(subparsers)."""
