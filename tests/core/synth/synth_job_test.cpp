// The synthetic benchmark end to end on the tiny preset: byte-identical
// output for a seed, different cities for different seeds, positives and
// negatives in every split, nuisance columns that vary, clear errors, and
// no structure file after an interrupted run.

#include <QTemporaryDir>
#include <QtTest>

#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "core/eval/positives.h"
#include "core/io/structure_file.h"
#include "core/synth/synth_job.h"
#include "core/util/error.h"

using namespace stun;
namespace fs = std::filesystem;

namespace {

std::map<std::string, std::string> read_tree(const fs::path& root) {
  std::map<std::string, std::string> files;
  for (const auto& e : fs::recursive_directory_iterator(root)) {
    if (!e.is_regular_file()) continue;
    std::ifstream in(e.path(), std::ios::binary);
    std::ostringstream ss;
    ss << in.rdbuf();
    files[fs::relative(e.path(), root).string()] = ss.str();
  }
  return files;
}

// Columns of a CSV by header name.
std::map<std::string, std::vector<std::string>> read_csv(const fs::path& p) {
  std::ifstream in(p);
  std::string line;
  std::getline(in, line);
  std::vector<std::string> header;
  std::stringstream hs(line);
  for (std::string c; std::getline(hs, c, ',');) header.push_back(c);
  std::map<std::string, std::vector<std::string>> cols;
  while (std::getline(in, line)) {
    std::stringstream ls(line);
    size_t i = 0;
    for (std::string c; std::getline(ls, c, ',') && i < header.size(); ++i)
      cols[header[i]].push_back(c);
  }
  return cols;
}

double spread(const std::vector<std::string>& v) {
  double lo = 1e300, hi = -1e300;
  for (const auto& s : v) lo = std::min(lo, std::stod(s)), hi = std::max(hi, std::stod(s));
  return hi - lo;
}

synth::SynthOptions tiny(const QString& dir, uint64_t seed) {
  synth::SynthOptions o;
  o.out = dir.toStdString();
  o.preset = "tiny";
  o.seed = seed;
  return o;
}

}  // namespace

class SynthJobTest : public QObject {
  Q_OBJECT
  QTemporaryDir dir_;
  synth::SynthSummary first_;

 private slots:
  void initTestCase() {
    QVERIFY(dir_.isValid());
    first_ = synth::run_synth(tiny(dir_.path() + "/a", 7));
    qInfo("tiny preset: %.1f s", first_.seconds);
  }

  void layoutAndStructureFiles() {
    const fs::path root = (dir_.path() + "/a").toStdString();
    QVERIFY(synth::synth_dataset_complete(root));
    QCOMPARE(first_.splits.size(), size_t(3));
    for (const auto& s : first_.splits) {
      const PlaceDataset d =
          read_structure_file(root / "structure" / ("synthcity_" + s.name + ".mat"));
      QCOMPARE(d.split, s.name);
      QCOMPARE(d.name, std::string("synthcity"));
      QCOMPARE(d.num_db(), s.num_db);
      QCOMPARE(d.num_queries(), s.num_queries);
      QCOMPARE(d.pos_dist_thr, 25.0);
      QCOMPARE(d.pos_dist_sq_thr, 625.0);
      QCOMPARE(d.non_triv_pos_dist_sq_thr, 100.0);
      QVERIFY(d.utm_db(0, 0) > 500000.0);  // looks like UTM
      for (size_t i = 0; i < d.db_images.size(); i += 37) {
        QVERIFY2(fs::is_regular_file(root / "database" / d.db_images[i]), d.db_images[i].c_str());
      }
      for (size_t i = 0; i < d.q_images.size(); i += 17) {
        QVERIFY(fs::is_regular_file(root / "queries" / d.q_images[i]));
      }
      // >= 90% of queries have a positive within 10 m; every query has
      // negatives beyond 25 m.
      const Positives p10 = positives_within_radius(d.utm_db, d.utm_q, 10.0);
      const Positives p25 = positives_within_radius(d.utm_db, d.utm_q, 25.0);
      QVERIFY2(
          double(evaluated_queries(p10).size()) >= 0.9 * double(d.num_queries()),
          qPrintable(QString("%1 of %2").arg(evaluated_queries(p10).size()).arg(d.num_queries())));
      for (int64_t q = 0; q < d.num_queries(); ++q) QVERIFY(p25.count(q) < d.num_db());
      qInfo("%s: %lld db, %lld queries, %lld limited view, pixel r@1 %.3f", s.name.c_str(),
            (long long)s.num_db, (long long)s.num_queries, (long long)s.limited_view,
            s.pixel_recall1);
    }
  }

  // Train, val and test places are far apart: no test query is within 25 m
  // of a training database image.
  void splitsAreDisjoint() {
    const fs::path root = (dir_.path() + "/a").toStdString();
    const PlaceDataset train = read_structure_file(root / "structure/synthcity_train.mat");
    const PlaceDataset test = read_structure_file(root / "structure/synthcity_test.mat");
    const Positives cross = positives_within_radius(train.utm_db, test.utm_q, 25.0);
    QCOMPARE(int64_t(cross.indices.size()), int64_t(0));
  }

  void nuisanceColumnsVary() {
    const fs::path root = (dir_.path() + "/a").toStdString();
    auto cols = read_csv(root / "structure/synthcity_test_queries.csv");
    QCOMPARE(int64_t(cols["image"].size()), first_.splits.back().num_queries);
    for (const char* c : {"occluded_fraction", "view_openness", "brightness", "contrast",
                          "blur_sigma_px", "haze", "histogram_spread", "utm_east", "heading_deg"}) {
      QVERIFY2(cols.count(c), c);
      QVERIFY2(spread(cols[c]) > 0.0, c);
    }
    int limited = 0;
    for (const auto& v : cols["limited_view"]) limited += v != "none";
    QVERIFY(limited > 0);
    QCOMPARE(int64_t(limited), first_.splits.back().limited_view);
    for (const auto& v : cols["view_openness"]) QVERIFY(std::stod(v) >= 0.0 && std::stod(v) <= 1.0);
  }

  void sameSeedSameBytesOtherSeedOtherCity() {
    synth::run_synth(tiny(dir_.path() + "/b", 7));
    const auto a = read_tree((dir_.path() + "/a").toStdString());
    const auto b = read_tree((dir_.path() + "/b").toStdString());
    QCOMPARE(a.size(), b.size());
    for (const auto& [name, bytes] : a) {
      QVERIFY2(b.count(name) && b.at(name) == bytes, name.c_str());
    }
    synth::run_synth(tiny(dir_.path() + "/c", 8));
    const auto c = read_tree((dir_.path() + "/c").toStdString());
    QVERIFY(c.at("structure/synthcity_test.mat") != a.at("structure/synthcity_test.mat"));
    int differing = 0;
    for (const auto& [name, bytes] : a) differing += c.count(name) && c.at(name) != bytes;
    QVERIFY(differing > int(a.size()) * 9 / 10);
  }

  void badOptions() {
    synth::SynthOptions o = tiny(dir_.path() + "/bad", 1);
    o.preset = "huge";
    try {
      synth::run_synth(o);
      QFAIL("unknown preset accepted");
    } catch (const StunError& e) {
      QVERIFY(QString(e.what()).contains("huge"));
      QVERIFY(QString(e.what()).contains("tiny"));
    }
    o = tiny(dir_.path() + "/bad", 1);
    o.width = 3;
    QVERIFY_THROWS_EXCEPTION(StunError, synth::run_synth(o));
    // A file where the folder should be.
    std::ofstream((dir_.path() + "/afile").toStdString()) << "x";
    o = tiny(dir_.path() + "/afile/sub", 1);
    try {
      synth::run_synth(o);
      QFAIL("unwritable folder accepted");
    } catch (const StunError& e) {
      QVERIFY(QString(e.what()).contains("afile"));
    }
  }

  void interruptedRunLeavesNoStructureFile() {
    synth::SynthOptions o = tiny(dir_.path() + "/stopped", 3);
    int calls = 0;
    JobContext ctx;
    ctx.progress = [&](const Progress& p) {
      if (p.stage.rfind("queries", 0) == 0) ++calls;
    };
    ctx.stop = [&] { return calls > 0; };
    QVERIFY_THROWS_EXCEPTION(Cancelled, synth::run_synth(o, ctx));
    const fs::path root = (dir_.path() + "/stopped").toStdString();
    QVERIFY(!fs::exists(root / "manifest.json"));
    for (const char* s : {"train", "val", "test"}) {
      QVERIFY(!fs::exists(root / "structure" / (std::string("synthcity_") + s + ".mat")));
    }
    for (const auto& e : fs::recursive_directory_iterator(root)) {
      QVERIFY2(e.path().filename().string().find(".tmp-") == std::string::npos, e.path().c_str());
    }
  }
};

QTEST_APPLESS_MAIN(SynthJobTest)
#include "synth_job_test.moc"
