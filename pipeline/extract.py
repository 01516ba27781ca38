"""DVC entry point of the `extract` stage: `cafe-ad extract` (see cafe_ad/stages/extract.py)."""

import sys

from cafe_ad.cli import main

if __name__ == "__main__":  # guard: worker processes started with 'spawn' re-import this file
    sys.exit(main(["extract", *sys.argv[1:]]))
