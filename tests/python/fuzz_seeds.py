"""The seeds fuzz.py makes, as the scripts that run on them find them.

seeds_and_work(WORK, NAME): WORK/seeds (the run file, the city, the
checkpoint), refusing with a message when fuzz.py has not made them, and a
fresh, empty WORK/NAME for the script's own files.
"""

import os
import shutil


def seeds_and_work(work, name):
    seeds = os.path.join(os.path.abspath(work), "seeds")
    if not os.path.isfile(os.path.join(seeds, "done")):
        raise SystemExit("no seeds in %s: run fuzz.py --work %s first" % (seeds, work))
    own = os.path.join(os.path.abspath(work), name)
    shutil.rmtree(own, ignore_errors=True)
    os.makedirs(own)
    return seeds, own
