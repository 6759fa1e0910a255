// Preprocessing against hand values: BGR -> RGB, /255, ImageNet mean/std,
// CHW layout, the resize filters, an owned contiguous result, and errors.

#include <QtTest>

#include <opencv2/core.hpp>

#include "core/model/preprocess.h"
#include "core/util/error.h"

using namespace stun;

namespace {

double normalised(int value, int rgb_channel) {
  return (value / 255.0 - kImageNetMean[rgb_channel]) / kImageNetStd[rgb_channel];
}

bool near(const torch::Tensor& t, double expected) {
  return std::abs(t.item<double>() - expected) < 1e-5;
}

}  // namespace

class PreprocessTest : public QObject {
  Q_OBJECT
 private slots:
  void twoByTwoBgrImage() {
    // BGR pixels (row, col):
    //   (0,0) = (0, 128, 255)  -> RGB (255, 128, 0)
    //   (0,1) = (10, 20, 30)   -> RGB (30, 20, 10)
    //   (1,0) = (255, 255, 255)
    //   (1,1) = (0, 0, 0)
    // e.g. R at (0,0): (255/255 - 0.485) / 0.229 = 2.248908;
    //      G at (0,0): (128/255 - 0.456) / 0.224 = (0.501961 - 0.456) / 0.224 = 0.205182;
    //      B at (0,0): (0 - 0.406) / 0.225 = -1.804444.
    cv::Mat bgr(2, 2, CV_8UC3);
    bgr.at<cv::Vec3b>(0, 0) = {0, 128, 255};
    bgr.at<cv::Vec3b>(0, 1) = {10, 20, 30};
    bgr.at<cv::Vec3b>(1, 0) = {255, 255, 255};
    bgr.at<cv::Vec3b>(1, 1) = {0, 0, 0};
    const torch::Tensor t = preprocess_image(bgr, 2);
    QCOMPARE(t.sizes().vec(), (std::vector<int64_t>{3, 2, 2}));
    QCOMPARE(t.scalar_type(), torch::kFloat32);
    QVERIFY(t.is_contiguous());
    QVERIFY(near(t[0][0][0], 2.248908));
    QVERIFY(near(t[1][0][0], 0.205182));
    QVERIFY(near(t[2][0][0], -1.804444));
    const int rgb[2][2][3] = {{{255, 128, 0}, {30, 20, 10}}, {{255, 255, 255}, {0, 0, 0}}};
    for (int y = 0; y < 2; ++y)
      for (int x = 0; x < 2; ++x)
        for (int c = 0; c < 3; ++c)
          QVERIFY2(near(t[c][y][x], normalised(rgb[y][x][c], c)),
                   qPrintable(QString("c=%1 y=%2 x=%3").arg(c).arg(y).arg(x)));

    // The tensor owns its memory: changing the image afterwards changes nothing.
    const torch::Tensor before = t.clone();
    bgr.setTo(cv::Scalar(7, 7, 7));
    QVERIFY(torch::equal(t, before));
  }

  void downscalingAveragesTheArea() {
    // 4x4 grey, 255 in the four corners, 0 elsewhere -> 1x1.
    // INTER_AREA: 4 * 255 / 16 = 63.75, rounded to 64 in uint8. (INTER_LINEAR
    // would sample the four centre pixels and give 0.)
    cv::Mat grey = cv::Mat::zeros(4, 4, CV_8UC1);
    grey.at<uchar>(0, 0) = grey.at<uchar>(0, 3) = grey.at<uchar>(3, 0) = grey.at<uchar>(3, 3) = 255;
    const torch::Tensor t = preprocess_image(grey, 1);
    QCOMPARE(t.sizes().vec(), (std::vector<int64_t>{3, 1, 1}));
    for (int c = 0; c < 3; ++c) QVERIFY(near(t[c][0][0], normalised(64, c)));
  }

  void upscalingInterpolates() {
    // 1x2 BGR (0,0,0) | (200,100,50) -> 2x2 is not a shrink on the rows, so
    // INTER_LINEAR; both rows equal, left column darker than the right.
    cv::Mat bgr(1, 2, CV_8UC3);
    bgr.at<cv::Vec3b>(0, 0) = {0, 0, 0};
    bgr.at<cv::Vec3b>(0, 1) = {200, 100, 50};
    const torch::Tensor t = preprocess_image(bgr, 2);
    QVERIFY(torch::equal(t.select(1, 0), t.select(1, 1)));
    // Scale 1 along columns: pixels kept, R channel = 50 on the right.
    QVERIFY(near(t[0][0][1], normalised(50, 0)));
    QVERIFY(near(t[2][0][1], normalised(200, 2)));
    QVERIFY(near(t[0][0][0], normalised(0, 0)));
  }

  void bgraDropsAlpha() {
    cv::Mat bgra(1, 1, CV_8UC4, cv::Scalar(10, 20, 30, 99));
    const torch::Tensor t = preprocess_image(bgra, 1);
    QVERIFY(near(t[0][0][0], normalised(30, 0)));
    QVERIFY(near(t[2][0][0], normalised(10, 2)));
  }

  void batchStacks() {
    std::vector<cv::Mat> images{cv::Mat(5, 7, CV_8UC3, cv::Scalar(1, 2, 3)),
                                cv::Mat(9, 3, CV_8UC3, cv::Scalar(4, 5, 6))};
    const torch::Tensor b = preprocess_batch(images, 4);
    QCOMPARE(b.sizes().vec(), (std::vector<int64_t>{2, 3, 4, 4}));
    QVERIFY(b.is_contiguous());
    QVERIFY(torch::allclose(b[1], preprocess_image(images[1], 4)));
    QVERIFY(near(b[0][0][2][2], normalised(3, 0)));  // a constant image stays constant
  }

  void badImagesAreErrors() {
    QVERIFY_THROWS_EXCEPTION(StunError, preprocess_image(cv::Mat(), 8));
    QVERIFY_THROWS_EXCEPTION(StunError, preprocess_image(cv::Mat(2, 2, CV_16UC3), 8));
    QVERIFY_THROWS_EXCEPTION(StunError, preprocess_image(cv::Mat(2, 2, CV_8UC2), 8));
    QVERIFY_THROWS_EXCEPTION(std::exception,
                             stack_images({torch::zeros({3, 2, 2}), torch::zeros({3, 4, 4})}));
  }
};

QTEST_APPLESS_MAIN(PreprocessTest)
#include "preprocess_test.moc"
