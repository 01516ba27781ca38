"""DVC entry point of the `cache` stage: `cafe-ad cache` (see cafe_ad/stages/cache.py)."""

import sys

from cafe_ad.cli import main

if __name__ == "__main__":  # guard: worker processes started with 'spawn' re-import this file
    sys.exit(main(["cache", *sys.argv[1:]]))
