import sys

from cafe_ad.cli import main

sys.exit(main(["train", *sys.argv[1:]]))
