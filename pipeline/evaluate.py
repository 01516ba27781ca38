import sys

from cafe_ad.cli import main

sys.exit(main(["evaluate", *sys.argv[1:]]))
