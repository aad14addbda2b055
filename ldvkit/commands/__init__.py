"""One module per ``ldvkit`` sub-command (``add_parser(subparsers)`` and ``run(args)``)."""
