"""``python -m lessons check [PATH]``: validate lesson and exercise files (see lessons/cli.py)."""

from .cli import main

if __name__ == "__main__":
    raise SystemExit(main())
