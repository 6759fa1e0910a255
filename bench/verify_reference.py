#!/usr/bin/env python3
"""The anchor of bench_verify: the same work with OpenCV's own Python bindings.

  verify_reference.py DIR THREADS

SIFT (OpenCV's defaults, at most 4,000 features) on every view*.png of DIR,
in name order, then each image against the next: the two nearest by L2
(cv2.BFMatcher, exact), the ratio test at 0.8, and a fundamental matrix by
USAC MAGSAC++ (threshold 3 px, confidence 0.999, 10,000 iterations).
cv2 parallelises inside its own calls on THREADS threads. Each phase runs
three times and the best counts. Prints "images/s pairs/s mean-inliers" on
one line.
"""

import glob
import os
import sys
import time

import cv2
import numpy as np


def main():
    folder, threads = sys.argv[1], int(sys.argv[2])
    cv2.setNumThreads(threads)
    paths = sorted(glob.glob(os.path.join(folder, "view*.png")))
    images = [cv2.imread(p, cv2.IMREAD_GRAYSCALE) for p in paths]
    sift = cv2.SIFT_create(4000)
    extract = verify = float("inf")
    for _ in range(3):  # the best of three, as bench_verify
        t0 = time.perf_counter()
        feats = [sift.detectAndCompute(img, None) for img in images]
        extract = min(extract, time.perf_counter() - t0)
    matcher = cv2.BFMatcher(cv2.NORM_L2)
    for _ in range(3):
        t0 = time.perf_counter()
        inliers = verify_all(feats, matcher)
        verify = min(verify, time.perf_counter() - t0)
    print("%.3f %.3f %.3f" % (len(images) / extract, len(inliers) / verify, np.mean(inliers)))


def verify_all(feats, matcher):
    inliers = []
    for (ka, da), (kb, db) in zip(feats[:-1], feats[1:]):
        n = 0
        if da is not None and db is not None and len(ka) >= 2 and len(kb) >= 2:
            good = [m for m, s in matcher.knnMatch(da, db, k=2) if m.distance < 0.8 * s.distance]
            if len(good) >= 8:
                pa = np.float32([ka[m.queryIdx].pt for m in good])
                pb = np.float32([kb[m.trainIdx].pt for m in good])
                f, mask = cv2.findFundamentalMat(pa, pb, cv2.USAC_MAGSAC, 3.0, 0.999, 10000)
                n = int(mask.sum()) if f is not None and mask is not None else 0
        inliers.append(n)
    return inliers


if __name__ == "__main__":
    main()
