import sys

from cafe_ad.cli import main

sys.exit(main(["extract", *sys.argv[1:]]))
