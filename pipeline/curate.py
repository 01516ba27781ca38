"""DVC entry point of the `curate` stage: `cafe-ad curate --strategy NAME` (see cafe_ad/stages/curate.py)."""

import sys

from cafe_ad.cli import main

if __name__ == "__main__":  # guard: worker processes started with 'spawn' re-import this file
    sys.exit(main(["curate", *sys.argv[1:]]))
