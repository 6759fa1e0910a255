// core/verify/local_features.h: a textured scene and its image under a known
// homography (the fit finds the inliers, and they agree with the homography),
// an unrelated scene (almost none), ORB as well as SIFT, and bad input.

#include <QtTest>

#include <cmath>
#include <random>

#include <opencv2/imgproc.hpp>

#include "core/verify/local_features.h"
#include "tests/support/expect_error.h"
#include "tests/support/textured_scene.h"

using namespace stun;

using stun::testing::known_homography;
using stun::testing::scene;

class LocalFeaturesTest : public QObject {
  Q_OBJECT

 private slots:
  void aKnownHomographyIsFound() {
    const cv::Mat a = scene(1);
    cv::Mat b;
    const cv::Matx33d h = known_homography();
    cv::warpPerspective(a, b, cv::Mat(h), a.size(), cv::INTER_LINEAR, cv::BORDER_REFLECT);
    FeatureOptions fo;
    const LocalFeatures fa = extract_features(a, fo), fb = extract_features(b, fo);
    QVERIFY2(fa.size() > 200 && fb.size() > 200, qPrintable(QString::number(fa.size())));
    QCOMPARE(fa.descriptors.cols, 128);
    QCOMPARE(fa.width, 480);
    MatchOptions mo;
    mo.model = GeometricModel::Homography;
    const PairVerification v = verify_pair(fa, fb, mo);
    QVERIFY2(v.inliers > 100, qPrintable(QString::number(v.inliers)));
    // Every inlier agrees with the true homography to within the threshold
    // (and a little for the fit's own error).
    int agree = 0;
    for (size_t k = 0; k < v.matches.size(); ++k) {
      if (!v.inlier[k]) continue;
      const cv::Vec3d p(fa.points.at<float>(v.matches[k].first, 0),
                        fa.points.at<float>(v.matches[k].first, 1), 1.0);
      const cv::Vec3d q = h * p;
      const double dx = q[0] / q[2] - fb.points.at<float>(v.matches[k].second, 0);
      const double dy = q[1] / q[2] - fb.points.at<float>(v.matches[k].second, 1);
      agree += std::hypot(dx, dy) < 4.0 ? 1 : 0;
    }
    QVERIFY2(agree >= v.inliers * 95 / 100,
             qPrintable(QString("%1 of %2").arg(agree).arg(v.inliers)));
    // The fundamental matrix (the default) keeps them too.
    const PairVerification f = verify_pair(fa, fb, MatchOptions());
    QVERIFY2(f.inliers > 100, qPrintable(QString::number(f.inliers)));
    // Deterministic: the same pair gives the same count.
    QCOMPARE(verify_pair(fa, fb, MatchOptions()).inliers, f.inliers);
  }

  // An unrelated scene: a fundamental matrix, which only asks each match to
  // lie near an epipolar line, still fits a few chance matches; a homography
  // almost none. Both an order of magnitude below the related pair.
  void anUnrelatedSceneHasAlmostNone() {
    FeatureOptions fo;
    const LocalFeatures fa = extract_features(scene(1), fo), fc = extract_features(scene(2), fo);
    const cv::Mat a = scene(1);
    cv::Mat b;
    cv::warpPerspective(a, b, cv::Mat(known_homography()), a.size());
    const LocalFeatures fb = extract_features(b, fo);
    MatchOptions h;
    h.model = GeometricModel::Homography;
    const PairVerification f_unrelated = verify_pair(fa, fc, MatchOptions());
    const PairVerification f_related = verify_pair(fa, fb, MatchOptions());
    const PairVerification h_unrelated = verify_pair(fa, fc, h);
    const PairVerification h_related = verify_pair(fa, fb, h);
    const QString counts = QString("fundamental %1 unrelated, %2 related; homography %3, %4")
                               .arg(f_unrelated.inliers)
                               .arg(f_related.inliers)
                               .arg(h_unrelated.inliers)
                               .arg(h_related.inliers);
    QVERIFY2(f_unrelated.inliers * 10 < f_related.inliers, qPrintable(counts));
    QVERIFY2(h_unrelated.inliers < 12 && h_unrelated.inliers * 20 < h_related.inliers,
             qPrintable(counts));
  }

  void orbAndUpscalingWork() {
    const cv::Mat a = scene(3);
    cv::Mat b;
    cv::warpPerspective(a, b, cv::Mat(known_homography()), a.size());
    FeatureOptions orb;
    orb.kind = FeatureKind::Orb;
    const LocalFeatures oa = extract_features(a, orb), ob = extract_features(b, orb);
    QCOMPARE(oa.descriptors.type(), CV_8U);
    QCOMPARE(oa.descriptors.cols, 32);
    MatchOptions mo;
    mo.model = GeometricModel::Homography;
    QVERIFY2(verify_pair(oa, ob, mo).inliers > 50,
             qPrintable(QString::number(verify_pair(oa, ob, mo).inliers)));
    // A small image upscaled 2x gives more features than as stored.
    cv::Mat small;
    cv::resize(a, small, cv::Size(128, 96), 0, 0, cv::INTER_AREA);
    FeatureOptions up;
    up.upscale = 2.0;
    const LocalFeatures s1 = extract_features(small, FeatureOptions());
    const LocalFeatures s2 = extract_features(small, up);
    QCOMPARE(s2.scale, 2.0);
    QCOMPARE(s2.width, 128);
    QVERIFY2(s2.size() > s1.size(), qPrintable(QString("%1 vs %2").arg(s2.size()).arg(s1.size())));
  }

  void badInputIsRefused() {
    EXPECT_STUN_ERROR(extract_features(cv::Mat(), FeatureOptions()), "image", "empty");
    FeatureOptions orb;
    orb.kind = FeatureKind::Orb;
    const LocalFeatures s = extract_features(scene(1), FeatureOptions());
    const LocalFeatures o = extract_features(scene(1), orb);
    EXPECT_STUN_ERROR(verify_pair(s, o, MatchOptions()), "features", "different kinds");
    EXPECT_STUN_ERROR(parse_feature_kind("surf"), "sift or orb", "surf");
    EXPECT_STUN_ERROR(parse_geometric_model("affine"), "fundamental or homography", "affine");
    // Too few features: no model, 0 inliers, no error.
    const cv::Mat flat(64, 64, CV_8UC1, cv::Scalar(128));
    const LocalFeatures none = extract_features(flat, FeatureOptions());
    QCOMPARE(none.size(), 0);
    QCOMPARE(verify_pair(none, s, MatchOptions()).inliers, 0);
  }
};

QTEST_GUILESS_MAIN(LocalFeaturesTest)
#include "local_features_test.moc"
