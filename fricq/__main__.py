"""``python -m fricq``: the ``fricq`` command."""

from fricq.cli import main

if __name__ == "__main__":
    main()
