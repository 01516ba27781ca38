"""DVC entry point of the `analyze` stage: `cafe-ad analyze` (see cafe_ad/stages/analyze.py)."""

import sys

from cafe_ad.cli import main

if __name__ == "__main__":  # guard: worker processes started with 'spawn' re-import this file
    sys.exit(main(["analyze", *sys.argv[1:]]))
