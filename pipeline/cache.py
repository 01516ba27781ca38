import sys

from cafe_ad.cli import main

sys.exit(main(["cache", *sys.argv[1:]]))
