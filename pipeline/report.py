import sys

from cafe_ad.cli import main

sys.exit(main(["report", *sys.argv[1:]]))
