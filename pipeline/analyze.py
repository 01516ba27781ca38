import sys

from cafe_ad.cli import main

sys.exit(main(["analyze", *sys.argv[1:]]))
