"""DVC entry point of the `mine` stage: `cafe-ad mine` (see cafe_ad/stages/mine.py)."""

import sys

from cafe_ad.cli import main

if __name__ == "__main__":  # guard: worker processes started with 'spawn' re-import this file
    sys.exit(main(["mine", *sys.argv[1:]]))
