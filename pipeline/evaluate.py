"""DVC entry point of the `evaluate` stage: `cafe-ad evaluate` (see cafe_ad/stages/evaluate.py)."""

import sys

from cafe_ad.cli import main

if __name__ == "__main__":  # guard: worker processes started with 'spawn' re-import this file
    sys.exit(main(["evaluate", *sys.argv[1:]]))
