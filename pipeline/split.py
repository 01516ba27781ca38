import sys

from cafe_ad.cli import main

sys.exit(main(["split", *sys.argv[1:]]))
