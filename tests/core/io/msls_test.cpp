// MSLS folders (core/io/msls.h) as mapillary_sls's datasets/msls.py reads
// them, on folders laid out by tests/python/msls_writer.py with pandas'
// conventions (an unnamed index column, True/False, floats by repr), and
// the CSV reader under them (core/io/csv.h). Bad folders get a message that
// names the file, the line and the column.

#include <QProcess>
#include <QTemporaryDir>
#include <QtTest>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/io/csv.h"
#include "core/io/dataset_folder.h"
#include "core/io/msls.h"
#include "core/io/structure_file.h"
#include "tests/support/expect_error.h"

using namespace stun;
namespace fs = std::filesystem;

namespace {

std::string read_text(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

void write_text(const fs::path& p, const std::string& text) {
  std::ofstream out(p, std::ios::binary);
  out << text;
}

// Replaces the first `from` in the file by `to`.
void edit(const fs::path& p, const std::string& from, const std::string& to) {
  std::string t = read_text(p);
  const size_t at = t.find(from);
  QVERIFY2(at != std::string::npos, from.c_str());
  t.replace(at, from.size(), to);
  write_text(p, t);
}

}  // namespace

class MslsTest : public QObject {
  Q_OBJECT
  QTemporaryDir tmp_;
  fs::path dir_, source_;
  PlaceDataset split_;

  // A fresh MSLS folder (cph and sf from the same split, miami a test city).
  fs::path make_msls(const std::string& name) {
    const fs::path out = dir_ / name;
    QProcess py;
    py.start(
        "/usr/bin/python3",
        {qEnvironmentVariable("STUN_TEST_SOURCE_DIR") + "/python/msls_writer.py",
         QString::fromStdString((source_ / "split_test.mat").string()),
         QString::fromStdString((source_ / "db").string()),
         QString::fromStdString((source_ / "q").string()), QString::fromStdString(out.string()),
         "--city", "cph", "--city", "sf", "--test-city", "miami"});
    if (!py.waitForFinished(60000) || py.exitCode() != 0) {
      qWarning() << py.readAllStandardError();
      return {};
    }
    return out;
  }

 private Q_SLOTS:
  void initTestCase() {
    dir_ = tmp_.path().toStdString();
    source_ = dir_ / "source";
    fs::create_directories(source_ / "db");
    fs::create_directories(source_ / "q");
    PlaceDataset& d = split_;
    d.name = "split";
    d.split = "test";
    d.utm_db = MatrixD(30, 2);
    d.utm_q = MatrixD(12, 2);
    for (int64_t i = 0; i < 30; ++i) {
      d.utm_db(i, 0) = 345000.0 + 7.5 * double(i);
      d.utm_db(i, 1) = 6170000.0 + 0.25 * double(i % 5);
      d.db_images.push_back("d" + std::to_string(i) + ".jpg");
      write_text(source_ / "db" / d.db_images.back(), "jpeg bytes");
    }
    for (int64_t i = 0; i < 12; ++i) {
      d.utm_q(i, 0) = 345001.0 + 18.0 * double(i);
      d.utm_q(i, 1) = 6170002.0;
      d.q_images.push_back("q" + std::to_string(i) + ".jpg");
      write_text(source_ / "q" / d.q_images.back(), "jpeg bytes");
    }
    write_structure_file(source_ / "split_test.mat", d);
  }

  void reads_a_city_as_msls_py_does() {
    const fs::path root = make_msls("plain");
    QVERIFY(!root.empty());
    QVERIFY(is_msls_folder(root));
    QVERIFY(is_msls_folder(root / "train_val" / "cph"));
    QVERIFY(!is_msls_folder(source_));
    const MslsLayout layout = scan_msls(root);
    QCOMPARE(layout.train_val, (std::vector<std::string>{"cph", "sf"}));
    QCOMPARE(layout.test, std::vector<std::string>{"miami"});
    const MslsCity c = read_msls_city(layout, "cph");
    // Panoramas: every 7th from the second (db 1, 8, 15, 22, 29; q 1, 8).
    QCOMPARE(c.db_panoramas, int64_t(5));
    QCOMPARE(c.q_panoramas, int64_t(2));
    QCOMPARE(c.data.num_db(), int64_t(25));
    QCOMPARE(c.data.num_queries(), int64_t(10));
    QVERIFY(c.has_sequences);
    QCOMPARE(c.data.pos_dist_thr, 25.0);
    QCOMPARE(c.data.stun_radius(), 25.0);
    QCOMPARE(c.data.db_root, (root / "train_val").string());
    // Names are the keys' images under the city; the key is the file stem.
    const std::string& first = c.data.q_images.front();
    QVERIFY2(first.rfind("cph/query/images/", 0) == 0 && first.size() == 17 + 22 + 4,
             first.c_str());
    QVERIFY(fs::exists(root / "train_val" / first));
    // Positions follow postprocessed.csv, panoramas left out: query 2 of
    // the source is the second kept one.
    QCOMPARE(c.data.utm_q(1, 0), split_.utm_q(2, 0));
    QCOMPARE(c.data.utm_db(1, 0), split_.utm_db(2, 0));
    // night: source queries 3, 7, 11; view_direction cycles F F B S.
    const Attribute* night = find_attribute(c.data.q_attributes, "night");
    const Attribute* view = find_attribute(c.data.q_attributes, "view_direction");
    const Attribute* seq = find_attribute(c.data.q_attributes, "sequence");
    QVERIFY(night && view && seq && find_attribute(c.data.q_attributes, "control_panel"));
    QCOMPARE(night->numbers,
             (std::vector<double>{0, 0, 1, 0, 0, 0, 1, 0, 0, 1}));  // source 0 2 3 4 5 6 7 9 10 11
    QCOMPARE(view->labels.front(), std::string("Forward"));
    QCOMPARE(view->labels[2], std::string("Sideways"));  // source query 3
    QCOMPARE(seq->labels[0], seq->labels[1]);            // frames 0 and 2 of one sequence
  }

  void panoramas_can_be_kept_and_cities_chosen() {
    const fs::path root = make_msls("keep");
    MslsOptions o;
    o.keep_panoramas = true;
    o.cities = {"sf"};
    const auto cities = read_msls(root, o);
    QCOMPARE(cities.size(), size_t(1));
    QCOMPARE(cities[0].name, std::string("sf"));
    QCOMPARE(cities[0].data.num_db(), int64_t(30));
    QCOMPARE(cities[0].data.num_queries(), int64_t(12));
    // A city folder on its own reads the same city.
    const auto one = read_msls(root / "train_val" / "sf", o);
    QCOMPARE(one.size(), size_t(1));
    QCOMPARE(one[0].data.q_images, cities[0].data.q_images);
    QCOMPARE(one[0].data.db_root, cities[0].data.db_root);
    // read_dataset_source: every city of train_val by default.
    DatasetSource s;
    s.path = root;
    const auto places = read_dataset_source(s);
    QCOMPARE(places.size(), size_t(2));
    QCOMPARE(places[0].first, std::string("cph"));
    QCOMPARE(split_city_list(" cph, ,sf "), (std::vector<std::string>{"cph", "sf"}));
  }

  void bad_folders_name_the_file_and_the_problem() {
    const fs::path root = make_msls("bad");
    const MslsLayout layout = scan_msls(root);
    const fs::path q = root / "train_val" / "cph" / "query";
    EXPECT_STUN_ERROR(read_msls_city(layout, "miami"), "miami", "without positions");
    EXPECT_STUN_ERROR(read_msls_city(layout, "oslo"), "oslo", "it has: cph, sf");
    DatasetSource s;
    s.path = root;
    s.db_root = source_;
    EXPECT_STUN_ERROR(read_dataset_source(s), root.string(), "--db-root");
    DatasetSource m;
    m.path = source_ / "split_test.mat";
    m.cities = {"cph"};
    EXPECT_STUN_ERROR(read_dataset_source(m), "split_test.mat", "--cities");
    m.cities.clear();
    m.path = source_;
    EXPECT_STUN_ERROR(read_dataset_source(m), source_.string(), "neither");

    const fs::path post = q / "postprocessed.csv";
    const std::string good = read_text(post);
    edit(post, "northing", "north");
    EXPECT_STUN_ERROR(read_msls_city(layout, "cph"), post.string(), "no column 'northing'");
    write_text(post, good);
    // The easting of the third row (line 4) is not a number.
    std::string t = good;
    size_t line = 0;
    for (int i = 0; i < 3; ++i) line = t.find('\n', line) + 1;
    const size_t a = t.find(',', t.find(',', line) + 1) + 1;
    t.replace(a, t.find(',', a) - a, "east");
    write_text(post, t);
    EXPECT_STUN_ERROR(read_msls_city(layout, "cph"), post.string() + ":4: column 'easting'",
                      "'east', expected a number");
    write_text(post, good);

    const fs::path raw = q / "raw.csv";
    const std::string raw_good = read_text(raw);
    edit(raw, "\n1,", "\n1,x");  // row 1's key no longer matches
    EXPECT_STUN_ERROR(read_msls_city(layout, "cph"), raw.string() + ":3: column 'key'",
                      "same images in the same order");
    write_text(raw, raw_good);
    edit(raw, ",False\n", ",maybe\n");
    EXPECT_STUN_ERROR(read_msls_city(layout, "cph"), raw.string(), "expected True or False");
    // Every query a panorama: the city is empty.
    t = raw_good;
    for (size_t p = t.find(",False"); p != std::string::npos; p = t.find(",False", p))
      t.replace(p, 6, ",True");
    write_text(raw, t);
    EXPECT_STUN_ERROR(read_msls_city(layout, "cph"), q.string(),
                      "no query images once its 12 panoramas are left out");
    fs::remove(raw);
    EXPECT_STUN_ERROR(read_msls_city(layout, "cph"), raw.string(), "--keep-panoramas");
    MslsOptions keep;
    keep.keep_panoramas = true;
    QCOMPARE(read_msls_city(layout, "cph", keep).data.num_queries(), int64_t(12));
    write_text(raw, raw_good);

    const fs::path seq = q / "seq_info.csv";
    const std::string seq_good = read_text(seq);
    write_text(seq, seq_good.substr(0, seq_good.rfind('\n', seq_good.size() - 2) + 1));
    EXPECT_STUN_ERROR(read_msls_city(layout, "cph"), seq.string(), "11 rows");
    write_text(seq, seq_good);
    // A database with a header and no rows.
    const fs::path db_post = root / "train_val" / "cph" / "database" / "postprocessed.csv";
    write_text(db_post, read_text(db_post).substr(0, read_text(db_post).find('\n') + 1));
    fs::remove(root / "train_val" / "cph" / "database" / "raw.csv");
    fs::remove(root / "train_val" / "cph" / "database" / "seq_info.csv");
    EXPECT_STUN_ERROR(read_msls_city(layout, "cph", keep), "database", "has no database images");
    EXPECT_STUN_ERROR(scan_msls(source_), source_.string(), "not an MSLS folder");
  }

  void csv_follows_rfc_4180() {
    const CsvTable t = parse_csv(
        "\xEF\xBB\xBF,key,note\r\n0,a,\"x, y\"\r\n1,b,\"say "
        "\"\"hi\"\"\"\n2,c,\"two\nlines\"\n\n3,d,\n",
        "t.csv");
    QCOMPARE(t.header, (std::vector<std::string>{"", "key", "note"}));
    QCOMPARE(t.num_rows(), size_t(4));
    QCOMPARE(t.rows[0][2], std::string("x, y"));
    QCOMPARE(t.rows[1][2], std::string("say \"hi\""));
    QCOMPARE(t.rows[2][2], std::string("two\nlines"));
    QCOMPARE(t.rows[3][2], std::string(""));
    QCOMPARE(t.line[3], int64_t(7));  // after the two-line cell and a blank line
    QVERIFY(std::isnan(t.number(3, 2, true)));
    EXPECT_STUN_ERROR(t.number(3, 2), "t.csv:7: column 'note'", "is empty");
    EXPECT_STUN_ERROR(parse_csv("a,b\n1,2,3\n", "w.csv"), "w.csv:2", "3 cells, the header has 2");
    EXPECT_STUN_ERROR(parse_csv("a,b\n1,\"open\n", "q.csv"), "q.csv:2", "not closed");
    EXPECT_STUN_ERROR(parse_csv("", "e.csv"), "e.csv", "empty file");
    EXPECT_STUN_ERROR(read_csv(dir_ / "none.csv"), "none.csv", "cannot open");
    EXPECT_STUN_ERROR(t.column("pano"), "t.csv", "no column 'pano' (it has: key, note)");
  }
};

QTEST_GUILESS_MAIN(MslsTest)
#include "msls_test.moc"
