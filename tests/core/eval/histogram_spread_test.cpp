// Histogram spread, hand-computed: grey and colour images, the 255 value
// that shares the last bin, and unreadable files.

#include <QTemporaryDir>
#include <QtTest>

#include <fstream>
#include <opencv2/imgcodecs.hpp>

#include "core/eval/histogram_spread.h"
#include "core/util/error.h"

using namespace stun;

class HistogramSpreadTest : public QObject {
  Q_OBJECT
 private slots:
  void flatImageHasZeroSpread() {
    const cv::Mat grey(8, 8, CV_8UC1, cv::Scalar(100));
    QCOMPARE(histogram_spread(grey), 0.0);
    QCOMPARE(grey_histogram(grey)[100], 64.0);
  }

  void blackAndWhite() {
    // Half 0, half 255: i_0.25 = 0 (cum .5), i_0.75 = 254 (255 is in bin 254).
    cv::Mat img(2, 2, CV_8UC1, cv::Scalar(0));
    img.at<uint8_t>(1, 0) = 255, img.at<uint8_t>(1, 1) = 255;
    QCOMPARE(histogram_spread(img), 254.0 / 255.0);
    QCOMPARE(grey_histogram(img)[254], 2.0);
  }

  void quartersOfGrey() {
    // Four values, a quarter each: cum reaches .25 at bin 0 and .75 at bin 100.
    cv::Mat img(1, 4, CV_8UC1);
    img.at<uint8_t>(0, 0) = 0, img.at<uint8_t>(0, 1) = 50, img.at<uint8_t>(0, 2) = 100,
                       img.at<uint8_t>(0, 3) = 200;
    QCOMPARE(histogram_spread(img), 100.0 / 255.0);
  }

  void colourUsesLuminanceWeights() {
    // Red: floor(255 * .2125) = 54; green: floor(255 * .7154) = 182.
    cv::Mat img(1, 2, CV_8UC3);
    img.at<cv::Vec3b>(0, 0) = cv::Vec3b(0, 0, 255);  // BGR red
    img.at<cv::Vec3b>(0, 1) = cv::Vec3b(0, 255, 0);  // green
    const auto h = grey_histogram(img);
    QCOMPARE(h[54], 1.0);
    QCOMPARE(h[182], 1.0);
    QCOMPARE(histogram_spread(img), 128.0 / 255.0);
    // White: .2125 + .7154 + .0721 = 1 -> 255 -> last bin.
    const cv::Mat white(1, 1, CV_8UC3, cv::Scalar(255, 255, 255));
    QCOMPARE(grey_histogram(white)[254], 1.0);
  }

  void readsFilesAndRejectsDamagedOnes() {
    QTemporaryDir dir;
    const std::string ok = (dir.path() + "/a.png").toStdString();
    cv::imwrite(ok, cv::Mat(4, 4, CV_8UC3, cv::Scalar(10, 20, 30)));
    QCOMPARE(read_image(ok).channels(), 3);
    const std::string bad = (dir.path() + "/broken.jpg").toStdString();
    std::ofstream(bad) << "not a jpeg";
    try {
      read_image(bad);
      QFAIL("damaged image accepted");
    } catch (const StunError& e) {
      QVERIFY(QString(e.what()).contains("broken.jpg"));
      QVERIFY(QString(e.what()).contains("cannot decode"));
    }
    QVERIFY_THROWS_EXCEPTION(StunError, read_image((dir.path() + "/missing.png").toStdString()));
  }
};

QTEST_APPLESS_MAIN(HistogramSpreadTest)
#include "histogram_spread_test.moc"
