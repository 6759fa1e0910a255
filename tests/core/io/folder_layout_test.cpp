// Datasets with positions in the file names (docs/formats.md "Folder layout
// with positions in the file names"): parsing the names, finding the split
// from a dataset root or a split folder, and rejecting files that do not
// follow the convention.

#include <QTemporaryDir>
#include <QtTest>

#include <filesystem>
#include <fstream>
#include <functional>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "core/io/folder_layout.h"
#include "core/util/error.h"
#include "tests/support/expect_error.h"

using namespace stun;
namespace fs = std::filesystem;

namespace {

// A tiny real image (OpenCV picks PNG or JPEG from the extension, in any case).
void write_image(const fs::path& p) {
  fs::create_directories(p.parent_path());
  const cv::Mat pixels(4, 6, CV_8UC3, cv::Scalar(20, 120, 220));
  QVERIFY(cv::imwrite(p.string(), pixels));
}

void write_text(const fs::path& p, const std::string& text) {
  fs::create_directories(p.parent_path());
  std::ofstream(p) << text;
}

// VPR-datasets-downloader's name for a position.
std::string vpr_name(const std::string& east, const std::string& north, const char* ext = ".png") {
  return "@" + east + "@" + north + "@17@T@40.44@-79.99@pano" + east + "@@@@@" + ext;
}

}  // namespace

class FolderLayoutTest : public QObject {
  Q_OBJECT

 private slots:
  void parseUtmFromName_data() {
    QTest::addColumn<QString>("name");
    QTest::addColumn<bool>("ok");
    QTest::addColumn<double>("east");
    QTest::addColumn<double>("north");
    QTest::newRow("full name") << QString("@585001.5@4477002.25@17@T@40.44@-79.99@abc@@@@@.jpg")
                               << true << 585001.5 << 4477002.25;
    QTest::newRow("only two fields") << QString("@1@2@.png") << true << 1.0 << 2.0;
    QTest::newRow("rest empty") << QString("@10@20@@@@@@.jpg") << true << 10.0 << 20.0;
    QTest::newRow("plus sign") << QString("@-3.5e2@+0@x.jpg") << false << 0.0 << 0.0;
    QTest::newRow("negative, exponent") << QString("@-3.5e2@7E1@x.jpg") << true << -350.0 << 70.0;
    QTest::newRow("with folders") << QString("sub/dir/@4@5@.jpg") << true << 4.0 << 5.0;
    QTest::newRow("no @") << QString("000414_pitch1_yaw10.jpg") << false << 0.0 << 0.0;
    QTest::newRow("one field") << QString("@585001.5.jpg") << false << 0.0 << 0.0;
    QTest::newRow("two fields, no closing @") << QString("@1@2.jpg") << false << 0.0 << 0.0;
    QTest::newRow("empty east") << QString("@@2@.jpg") << false << 0.0 << 0.0;
    QTest::newRow("text") << QString("@abc@2@.jpg") << false << 0.0 << 0.0;
    QTest::newRow("trailing junk") << QString("@1x@2@.jpg") << false << 0.0 << 0.0;
    QTest::newRow("space") << QString("@ 1@2@.jpg") << false << 0.0 << 0.0;
    QTest::newRow("nan") << QString("@nan@2@.jpg") << false << 0.0 << 0.0;
    QTest::newRow("inf") << QString("@1@inf@.jpg") << false << 0.0 << 0.0;
    QTest::newRow("not at the start") << QString("x@1@2@.jpg") << false << 0.0 << 0.0;
    QTest::newRow("empty") << QString("") << false << 0.0 << 0.0;
  }

  void parseUtmFromName() {
    QFETCH(QString, name);
    QFETCH(bool, ok);
    QFETCH(double, east);
    QFETCH(double, north);
    double e = -1, n = -1;
    QCOMPARE(parse_utm_from_name(name.toStdString(), e, n), ok);
    if (ok) {
      QCOMPARE(e, east);
      QCOMPARE(n, north);
    } else {
      QCOMPARE(e, -1.0);  // untouched on failure
      QCOMPARE(n, -1.0);
    }
  }

  // <root>/images/<split>/{database,queries}: names sorted, relative to the
  // roots (sub-folders kept), positions from the names.
  void readsDatasetRoot() {
    QTemporaryDir tmp;
    const fs::path root = fs::path(tmp.path().toStdString()) / "pitts_mini";
    const fs::path db = root / "images" / "test" / "database";
    const fs::path q = root / "images" / "test" / "queries";
    write_image(db / vpr_name("585003", "4477003"));
    write_image(db / vpr_name("585001.5", "4477001.25", ".jpg"));
    write_image(db / "sub" / vpr_name("585002", "4477002", ".JPG"));
    write_image(db / vpr_name("585004", "4477004", ".jpeg"));
    write_text(db / ".DS_Store", "hidden files are skipped");
    write_image(q / vpr_name("585010", "4477010"));
    write_text(q / ".hidden" / "not_an_image.txt", "hidden folders are skipped");
    write_image(root / "images" / "train" / "database" / vpr_name("1", "2"));  // other split

    const PlaceDataset d = read_folder_layout(root, "test");
    QCOMPARE(d.name, std::string("pitts_mini"));
    QCOMPARE(d.split, std::string("test"));
    QCOMPARE(fs::path(d.db_root), db);
    QCOMPARE(fs::path(d.q_root), q);
    const std::vector<std::string> names = {
        vpr_name("585001.5", "4477001.25", ".jpg"), vpr_name("585003", "4477003"),
        vpr_name("585004", "4477004", ".jpeg"), "sub/" + vpr_name("585002", "4477002", ".JPG")};
    QCOMPARE(d.db_images, names);
    QCOMPARE(d.q_images, std::vector<std::string>{vpr_name("585010", "4477010")});
    QCOMPARE(d.utm_db.shape(), std::string("4x2"));
    QCOMPARE(d.utm_db(0, 0), 585001.5);
    QCOMPARE(d.utm_db(0, 1), 4477001.25);
    QCOMPARE(d.utm_db(3, 0), 585002.0);
    QCOMPARE(d.utm_q(0, 1), 4477010.0);
    for (const std::string& n : d.db_images) QVERIFY(fs::is_regular_file(db / n));
    // Thresholds are NetVLAD's defaults.
    QCOMPARE(d.non_triv_pos_dist_sq_thr, 100.0);
  }

  void readsSplitFolder_data() {
    QTest::addColumn<QString>("sub");    // folder passed as root, under the temp dir
    QTest::addColumn<QString>("split");  // argument
    QTest::addColumn<QString>("name");
    QTest::addColumn<QString>("wantSplit");
    QTest::newRow("split folder of a dataset")
        << QString("msls/images/val") << QString("") << QString("msls") << QString("val");
    QTest::newRow("split folder, split given")
        << QString("msls/images/val") << QString("val") << QString("msls") << QString("val");
    QTest::newRow("trailing slash")
        << QString("msls/images/val/") << QString("") << QString("msls") << QString("val");
    QTest::newRow("plain folder") << QString("tokyo_night") << QString("") << QString("tokyo_night")
                                  << QString("tokyo_night");
    QTest::newRow("plain folder, split given")
        << QString("tokyo_night") << QString("test") << QString("tokyo_night") << QString("test");
  }

  // A folder holding database/ and queries/ directly.
  void readsSplitFolder() {
    QFETCH(QString, sub);
    QFETCH(QString, split);
    QFETCH(QString, name);
    QFETCH(QString, wantSplit);
    QTemporaryDir tmp;
    const fs::path base(tmp.path().toStdString());
    const fs::path dir = (base / sub.toStdString()).lexically_normal();
    write_image(dir / "database" / vpr_name("1", "2"));
    write_image(dir / "database" / vpr_name("3", "4"));
    write_image(dir / "queries" / vpr_name("5", "6", ".jpg"));

    const PlaceDataset d = read_folder_layout(base / sub.toStdString(), split.toStdString());
    QCOMPARE(QString::fromStdString(d.name), name);
    QCOMPARE(QString::fromStdString(d.split), wantSplit);
    QCOMPARE(d.num_db(), int64_t(2));
    QCOMPARE(d.num_queries(), int64_t(1));
    QCOMPARE(d.utm_db(1, 1), 4.0);
    QCOMPARE(fs::path(d.q_root).filename().string(), std::string("queries"));
  }

  void errors_data() {
    QTest::addColumn<int>("which");
    QTest::addColumn<QString>("named");
    QTest::addColumn<QString>("problem");
    QTest::newRow("no position in the name")
        << 0 << QString("000414_pitch1_yaw10.png")
        << QString("does not start with @<utm_east>@<utm_north>@");
    QTest::newRow("bad number") << 1 << QString("@58x5@4477@.jpg")
                                << QString("does not start with @<utm_east>");
    QTest::newRow("not an image") << 2 << QString("notes.txt") << QString("not an image");
    QTest::newRow("empty queries") << 3 << QString("queries") << QString("no images");
    QTest::newRow("empty database") << 4 << QString("database") << QString("no images");
    QTest::newRow("missing root") << 5 << QString("no_such_dataset")
                                  << QString("folder does not exist");
    QTest::newRow("dataset root without split")
        << 6 << QString("ds") << QString("pass a split (available: test, train)");
    QTest::newRow("unknown split")
        << 7 << QString("val") << QString("no such split with database/ and queries/");
    QTest::newRow("neither layout") << 8 << QString("loose") << QString("neither a dataset root");
    QTest::newRow("queries missing") << 9 << QString("ds") << QString("neither a dataset root");
  }

  // Each error names the file or folder at fault.
  void errors() {
    QFETCH(int, which);
    QFETCH(QString, named);
    QFETCH(QString, problem);
    QTemporaryDir tmp;
    const fs::path base(tmp.path().toStdString());
    const fs::path ds = base / "ds";
    const fs::path split_dir = ds / "images" / "test";
    write_image(split_dir / "database" / vpr_name("1", "2"));
    write_image(split_dir / "queries" / vpr_name("3", "4"));
    write_image(ds / "images" / "train" / "database" / vpr_name("1", "2"));
    write_image(ds / "images" / "train" / "queries" / vpr_name("1", "2"));
    fs::path root = ds;
    std::string split = "test";
    switch (which) {
      case 0:
        write_image(split_dir / "database" / "000414_pitch1_yaw10.png");
        break;
      case 1:
        write_image(split_dir / "queries" / "@58x5@4477@.jpg");
        break;
      case 2:
        write_text(split_dir / "database" / "notes.txt", "x");
        break;
      case 3:
        fs::remove(split_dir / "queries" / vpr_name("3", "4"));
        break;
      case 4:
        fs::remove(split_dir / "database" / vpr_name("1", "2"));
        break;
      case 5:
        root = base / "no_such_dataset";
        break;
      case 6:
        split = "";
        break;
      case 7:
        split = "val";
        break;
      case 8:
        root = base / "loose";
        write_image(root / vpr_name("1", "2"));
        break;
      case 9:
        root = ds / "images" / "test";
        fs::remove_all(root / "queries");
        break;
    }
    EXPECT_STUN_ERROR(read_folder_layout(root, split), named.toStdString(), problem.toStdString());
  }
};

QTEST_APPLESS_MAIN(FolderLayoutTest)
#include "folder_layout_test.moc"
