import sys

from cafe_ad.cli import main

sys.exit(main(["mine", *sys.argv[1:]]))
