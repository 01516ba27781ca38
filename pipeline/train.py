"""DVC entry point of the `train` stage: `cafe-ad train` (see cafe_ad/stages/train.py)."""

import sys

from cafe_ad.cli import main

if __name__ == "__main__":  # guard: worker processes started with 'spawn' re-import this file
    sys.exit(main(["train", *sys.argv[1:]]))
