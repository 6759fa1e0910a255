// core/jobs/verify_job.h with the feature cache, the run file's
// /verification and the two derived methods, on a run of real image files:
// two queries whose true matches sit below an unrelated image in the
// ranking. The verification finds the true matches (many inliers against
// almost none), re-ranking puts them first, and the cache is reused on a
// rerun, invalidated by a changed image or setting, rebuilt when damaged; a
// missing image is recorded as -1 and counted; a stopped job resumes.

#include <QTemporaryDir>
#include <QtTest>

#include <filesystem>
#include <fstream>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/eval/evaluation.h"
#include "core/io/run_file.h"
#include "core/io/run_file_rows.h"
#include "core/jobs/derived_methods.h"
#include "core/jobs/evaluate_run.h"
#include "core/jobs/verify_job.h"
#include "core/util/error.h"
#include "core/verify/feature_cache.h"
#include "tests/support/expect_error.h"
#include "tests/support/textured_scene.h"

using namespace stun;
namespace fs = std::filesystem;
using stun::testing::known_homography;
using stun::testing::scene;

namespace {

cv::Mat warped(const cv::Mat& a) {
  cv::Mat b;
  cv::warpPerspective(a, b, cv::Mat(known_homography()), a.size(), cv::INTER_LINEAR,
                      cv::BORDER_REFLECT);
  return b;
}

// Queries q0 = scene 1, q1 = scene 3; database db0 = scene 1 warped (q0's
// place), db1 = scene 2 (unrelated), db2 = scene 3 warped (q1's place).
// The method ranks the unrelated image first for q0 and last-but-one for q1.
RunFile make_run(const fs::path& dir) {
  fs::create_directories(dir / "db");
  fs::create_directories(dir / "q");
  cv::imwrite((dir / "db" / "db0.png").string(), warped(scene(1)));
  cv::imwrite((dir / "db" / "db1.png").string(), scene(2));
  cv::imwrite((dir / "db" / "db2.png").string(), warped(scene(3)));
  cv::imwrite((dir / "q" / "q0.png").string(), scene(1));
  cv::imwrite((dir / "q" / "q1.png").string(), scene(3));
  RunFile run;
  run.created = "2026-12-22T00:00:00Z";
  PlaceDataset& d = run.dataset;
  d.name = "verify test";
  d.split = "test";
  d.db_root = (dir / "db").string();
  d.q_root = (dir / "q").string();
  d.db_images = {"db0.png", "db1.png", "db2.png"};
  d.q_images = {"q0.png", "q1.png"};
  d.utm_db = MatrixD(3, 2);
  d.utm_q = MatrixD(2, 2);
  for (int i = 0; i < 3; ++i) d.utm_db(i, 0) = 100.0 * i;
  d.utm_q(1, 0) = 200.0;
  d.pos_dist_thr = 25;
  d.pos_dist_sq_thr = 625;
  d.non_triv_pos_dist_sq_thr = 100;
  run.radius_m = 10;
  run.positives.offsets = {0, 1, 2};
  run.positives.indices = {0, 2};
  MethodRecord m;
  m.name = "teacher";
  m.kind = "teacher";
  m.dim = 2;
  m.db_mu = MatrixF(3, 2);
  m.q_mu = MatrixF(2, 2);
  m.retrieval.preds = MatrixI64(2, 3);
  m.retrieval.dists = MatrixF(2, 3);
  const int64_t preds[2][3] = {{1, 0, 2}, {0, 2, 1}};
  for (int q = 0; q < 2; ++q)
    for (int j = 0; j < 3; ++j) {
      m.retrieval.preds(q, j) = preds[q][j];
      m.retrieval.dists(q, j) = 0.1f * float(j + 1);
    }
  run.methods.push_back(m);
  return run;
}

VerifyOptions options(int64_t k = 3) {
  VerifyOptions o;
  o.method = "teacher";
  o.k = k;
  o.threads = 2;
  return o;
}

}  // namespace

class VerifyJobTest : public QObject {
  Q_OBJECT

  QTemporaryDir tmp_;
  fs::path dir_, run_path_;

 private slots:
  void init() {
    dir_ = fs::path(tmp_.path().toStdString()) / QTest::currentTestFunction();
    fs::remove_all(dir_);
    run_path_ = dir_ / "run.h5";
    RunFile run = make_run(dir_);
    write_run_file(run_path_, run);
  }

  void theTrueMatchesHaveTheInliersAndRerankingPutsThemFirst() {
    const VerifyResult res = verify_run_file(run_path_, options());
    QCOMPARE(res.images, int64_t(5));
    QCOMPARE(res.images_cached, int64_t(0));
    QCOMPARE(res.pairs, int64_t(6));
    QCOMPARE(res.pairs_missing, int64_t(0));
    QCOMPARE(res.cache, dir_ / "verify_test.features.h5");
    QVERIFY(fs::exists(res.cache));

    RunFile run = read_run_file(run_path_, viewing_options());
    const VerificationRecord* v = run.find_verification("teacher");
    QVERIFY(v);
    QCOMPARE(v->inliers.rows, int64_t(2));
    QCOMPARE(v->inliers.cols, int64_t(3));
    QVERIFY(v->features.find("sift") != std::string::npos);
    QVERIFY(v->matching.find("MAGSAC") != std::string::npos);
    // q0's true match is at rank 2, q1's at rank 2 of its own ranking.
    QVERIFY2(v->inliers(0, 1) >= 100, std::to_string(v->inliers(0, 1)).c_str());
    QVERIFY2(v->inliers(1, 1) >= 100, std::to_string(v->inliers(1, 1)).c_str());
    // A fundamental matrix fits a few chance matches of unrelated scenes
    // too, but far fewer (local_features_test has the same bound).
    for (auto [q, j] : {std::pair{0, 0}, {0, 2}, {1, 0}, {1, 2}})
      QVERIFY2(v->inliers(q, j) * 5 < v->inliers(q, 1),
               (std::to_string(v->inliers(q, j)) + " against " + std::to_string(v->inliers(q, 1)))
                   .c_str());

    DerivedOptions d;
    d.kinds.clear();
    add_derived_methods(run, d);
    const MethodRecord* inl = run.find_method("teacher:inliers");
    const MethodRecord* rr = run.find_method("teacher:rerank");
    QVERIFY(inl && rr);
    QCOMPARE(inl->q_u[0], 1.0 / (1.0 + double(v->inliers(0, 0))));
    QCOMPARE(inl->retrieval.preds.data, run.methods[0].retrieval.preds.data);
    QCOMPARE(rr->retrieval.preds(0, 0), int64_t(0));
    QCOMPARE(rr->retrieval.preds(1, 0), int64_t(2));
    QCOMPARE(rr->retrieval.dists(0, 0), 0.2f);  // the base's distance of the match moved up
    QCOMPARE(rr->reranked_k, int64_t(3));
    QCOMPARE(rr->q_u[1], 1.0 / (1.0 + double(v->inliers(1, 1))));

    EvaluatedRun e;
    EvaluateRunOptions eo;
    eo.eval.n_values = {1, 2, 3};
    const std::string why = stun::testing::error_of([&] { e = evaluate_run(run, eo); });
    QVERIFY2(why.empty(), why.c_str());
    for (const auto& [name, m] : e.methods) {
      if (name == "teacher" || name == "teacher:inliers") QCOMPARE(m.recall.at(1), 0.0);
      if (name == "teacher:rerank") QCOMPARE(m.recall.at(1), 1.0);
    }
    QCOMPARE(e.derived_from.at("teacher:rerank"), std::string("teacher"));
  }

  void rerankingBreaksTiesByDistanceAndCountsMissingAsNone() {
    MethodRecord base;
    base.name = "b";
    base.kind = "teacher";
    base.dim = 4;
    base.retrieval.preds = MatrixI64(1, 4);
    base.retrieval.dists = MatrixF(1, 4);
    for (int j = 0; j < 4; ++j) {
      base.retrieval.preds(0, j) = 10 + j;
      base.retrieval.dists(0, j) = float(j);
    }
    VerificationRecord v;
    v.method = "b";
    v.inliers = MatrixI64(1, 3);
    v.inliers.data = {5, 9, 5};  // verified k = 3 of K = 4
    MethodRecord r = rerank_method(base, v);
    QCOMPARE(r.retrieval.preds.data, Storage<int64_t>({11, 10, 12, 13}));
    QCOMPARE(r.q_u[0], 0.1);
    v.inliers.data = {-1, 0, 2};
    r = rerank_method(base, v);
    QCOMPARE(r.retrieval.preds.data, Storage<int64_t>({12, 10, 11, 13}));
    QCOMPARE(inliers_method(base, v).q_u[0], 1.0);  // missing: no inliers
  }

  void aRerunReadsTheCacheAndAChangeInvalidatesIt() {
    const VerifyResult first = verify_run_file(run_path_, options());
    const VerifyResult again = verify_run_file(run_path_, options());
    QCOMPARE(again.images_cached, again.images);
    QCOMPARE(again.pairs_cached, again.pairs);
    QCOMPARE(again.record.inliers.data, first.record.inliers.data);

    // A changed image (other content, other size) is extracted again, and
    // its pairs verified again; the rest come from the cache.
    cv::Mat other = scene(9);
    cv::resize(other, other, cv::Size(400, 300));
    cv::imwrite((dir_ / "db" / "db1.png").string(), other);
    const VerifyResult changed = verify_run_file(run_path_, options());
    QCOMPARE(changed.images_cached, changed.images - 1);
    QCOMPARE(changed.pairs_cached, changed.pairs - 2);

    // Another setting: every image afresh, into the same file.
    VerifyOptions o = options();
    o.features.max_features = 500;
    const VerifyResult fewer = verify_run_file(run_path_, o);
    QCOMPARE(fewer.images_cached, int64_t(0));
    QCOMPARE(fewer.pairs_cached, int64_t(0));
    FeatureCache cache(fewer.cache);
    QCOMPARE(cache.entries(), int64_t(5 + 1 + 5));
    const RunFile run = read_run_file(run_path_, RunReadOptions(false));
    QVERIFY(run.find_verification("teacher")->features.find("at most 500") != std::string::npos);
    QCOMPARE(run.verification.size(), size_t(1));  // replaced, not added
  }

  void aMissingImageIsRecordedAndCounted() {
    fs::remove(dir_ / "db" / "db1.png");
    const VerifyResult res = verify_run_file(run_path_, options());
    QCOMPARE(res.images_missing, int64_t(1));
    QCOMPARE(res.pairs_missing, int64_t(2));
    QCOMPARE(res.record.inliers(0, 0), int64_t(-1));
    QCOMPARE(res.record.inliers(1, 2), int64_t(-1));
    QVERIFY(res.record.inliers(0, 1) >= 100);
    QCOMPARE(res.record.missing(), int64_t(2));
    QVERIFY(!res.notes.empty());
    const std::string& n = res.notes.back();
    QVERIFY2(n.find("1 of 5 images") != std::string::npos && n.find("db1.png") != std::string::npos,
             n.c_str());
    // The run file keeps the -1.
    QCOMPARE(read_run_file(run_path_, RunReadOptions(false)).verification[0].missing(), int64_t(2));
  }

  void aDamagedCacheIsMovedAsideAndRebuilt() {
    const VerifyResult first = verify_run_file(run_path_, options());
    {
      std::fstream f(first.cache, std::ios::in | std::ios::out | std::ios::binary);
      f.seekp(0);
      f << "this is not HDF5 any more";
    }
    const VerifyResult res = verify_run_file(run_path_, options());
    QCOMPARE(res.images_cached, int64_t(0));
    QCOMPARE(res.record.inliers.data, first.record.inliers.data);
    QVERIFY(!res.notes.empty());
    QVERIFY2(res.notes[0].find("not a usable feature cache") != std::string::npos,
             res.notes[0].c_str());
    fs::path aside = first.cache;
    aside += ".damaged";
    QVERIFY(fs::exists(aside));
    // A file of another kind is not taken for a cache either.
    fs::copy_file(run_path_, first.cache, fs::copy_options::overwrite_existing);
    const VerifyResult other = verify_run_file(run_path_, options());
    QVERIFY(!other.notes.empty() && other.notes[0].find("stun-features") != std::string::npos);
  }

  void aStoppedJobResumesFromTheCache() {
    bool verifying = false;
    JobContext ctx;
    ctx.progress = [&](const Progress& p) { verifying = p.stage == "geometric verification"; };
    ctx.stop = [&] { return verifying; };
    QVERIFY_THROWS_EXCEPTION(Cancelled, verify_run_file(run_path_, options(), ctx));
    QVERIFY(!read_run_file(run_path_, RunReadOptions(false)).find_verification("teacher"));
    const VerifyResult res = verify_run_file(run_path_, options());
    QCOMPARE(res.images_cached, res.images);
    QVERIFY(res.record.inliers(0, 1) >= 100);
  }

  void badRequestsAreRefusedNamingTheProblem() {
    VerifyOptions o = options();
    o.method = "nope";
    EXPECT_STUN_ERROR_AT(verify_run_file(run_path_, o), run_path_.string(), "no method 'nope'");
    o = options(4);
    EXPECT_STUN_ERROR_AT(verify_run_file(run_path_, o), run_path_.string(), "outside 1..3");
    VerificationRecord v;
    v.method = "teacher";
    v.inliers = MatrixI64(2, 4, 1);
    EXPECT_STUN_ERROR(store_verification(run_path_, v), run_path_.string(), "1 <= k <= 3");
    v.inliers = MatrixI64(2, 2, -2);
    EXPECT_STUN_ERROR(store_verification(run_path_, v), run_path_.string(), "is -2");
    v.method = "stun";
    v.inliers = MatrixI64(2, 2, 1);
    EXPECT_STUN_ERROR(store_verification(run_path_, v), "/verification/stun",
                      "a method the run does not hold");
    // The file is as it was.
    QVERIFY(read_run_file(run_path_, RunReadOptions(false)).verification.empty());
  }

  void theVerificationSurvivesEveryRewriteOfTheRun() {
    (void)verify_run_file(run_path_, options(2));
    RunFile run = read_run_file(run_path_);
    const fs::path copy = dir_ / "copy.h5";
    write_run_file(copy, run);
    const RunFile back = read_run_file(copy);
    QCOMPARE(back.verification.size(), size_t(1));
    QCOMPARE(back.verification[0].inliers.data, run.verification[0].inliers.data);
    QCOMPARE(back.verification[0].matching, run.verification[0].matching);
    QCOMPARE(back.verification[0].created, run.verification[0].created);
  }
};

QTEST_GUILESS_MAIN(VerifyJobTest)
#include "verify_job_test.moc"
