"""DVC entry point of the `report` stage: `cafe-ad report` (see cafe_ad/stages/report.py)."""

import sys

from cafe_ad.cli import main

if __name__ == "__main__":  # guard: worker processes started with 'spawn' re-import this file
    sys.exit(main(["report", *sys.argv[1:]]))
