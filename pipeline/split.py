"""DVC entry point of the `split` stage: `cafe-ad split` (see cafe_ad/stages/split.py)."""

import sys

from cafe_ad.cli import main

if __name__ == "__main__":  # guard: worker processes started with 'spawn' re-import this file
    sys.exit(main(["split", *sys.argv[1:]]))
