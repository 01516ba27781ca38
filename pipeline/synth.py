"""DVC entry point of the `synth` stage: `cafe-ad synth` (see cafe_ad/stages/synth.py)."""

import sys

from cafe_ad.cli import main

if __name__ == "__main__":  # guard: worker processes started with 'spawn' re-import this file
    sys.exit(main(["synth", *sys.argv[1:]]))
