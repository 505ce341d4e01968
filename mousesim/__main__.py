import sys

try:
    from .cli import main
except KeyboardInterrupt:  # Ctrl-C while the command line is being imported
    print("mousesim: interrupted", file=sys.stderr)
    raise SystemExit(130) from None

raise SystemExit(main())
