"""DVC entry point of the `browse` stage: `cafe-ad browse` (see cafe_ad/stages/browse.py)."""

import sys

from cafe_ad.cli import main

if __name__ == "__main__":  # guard: worker processes started with 'spawn' re-import this file
    sys.exit(main(["browse", *sys.argv[1:]]))
