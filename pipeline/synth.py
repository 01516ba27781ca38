import sys

from cafe_ad.cli import main

sys.exit(main(["synth", *sys.argv[1:]]))
