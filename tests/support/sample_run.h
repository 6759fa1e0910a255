#pragma once
// A sample run for the run-file tests (header only): a complete run with two
// methods ("teacher" with Ds = 0, then "stun" with Ds = D), training curves
// for both and non-ASCII text everywhere text can go, and the comparison of
// everything a run file stores.

#include <QtTest>

#include <cstdint>
#include <random>

#include "core/io/run_file.h"

namespace stun::testing {

inline MatrixF random_matrix(int64_t rows, int64_t cols, std::mt19937& rng, float lo, float hi) {
  std::uniform_real_distribution<float> u(lo, hi);
  MatrixF m(rows, cols);
  for (float& v : m.data) v = u(rng);
  return m;
}

// A complete run: Ndb database and Nq query images, two methods in
// non-alphabetical order ("teacher" with Ds = 0, then "stun" with Ds = D),
// training curves for both, and non-ASCII text everywhere text can go.
inline RunFile make_run(int64_t ndb = 40, int64_t nq = 12, int64_t d = 16, int64_t k = 5) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> jitter(-30.0, 30.0);
  RunFile run;
  run.created = "2024-05-01T12:00:00Z";
  run.tool = "stun-studio test";
  PlaceDataset& ds = run.dataset;
  ds.name = "Straße-Zürich";
  ds.split = "test";
  ds.db_root = "/daten/städte/database";
  ds.q_root = "/daten/städte/queries_real";
  ds.pos_dist_thr = 25.0;
  ds.pos_dist_sq_thr = 600.0;  // not 25^2, so a derived value would show
  ds.non_triv_pos_dist_sq_thr = 100.0;
  run.radius_m = 10.0;
  ds.utm_db = MatrixD(ndb, 2);
  for (int64_t i = 0; i < ndb; ++i) {
    ds.db_images.push_back("000/bild_ö_" + std::to_string(i) + "_東京.jpg");
    ds.utm_db(i, 0) = 585000.0 + 3.0 * double(i);
    ds.utm_db(i, 1) = 4477000.0 + 0.5 * double(i);
  }
  ds.utm_q = MatrixD(nq, 2);
  for (int64_t q = 0; q < nq; ++q) {
    ds.q_images.push_back("q/αβγ_" + std::to_string(q) + ".jpg");
    ds.utm_q(q, 0) = 585000.0 + jitter(rng) + 60.0;
    ds.utm_q(q, 1) = 4477000.0 + jitter(rng) / 10.0 + 10.0;
  }
  // Positives by brute force at radius_m.
  run.positives.offsets = {0};
  for (int64_t q = 0; q < nq; ++q) {
    for (int64_t i = 0; i < ndb; ++i) {
      double dx = ds.utm_db(i, 0) - ds.utm_q(q, 0), dy = ds.utm_db(i, 1) - ds.utm_q(q, 1);
      if (dx * dx + dy * dy <= run.radius_m * run.radius_m) run.positives.indices.push_back(i);
    }
    run.positives.offsets.push_back(int64_t(run.positives.indices.size()));
  }

  auto retrieval = [&](int64_t shift) {
    Retrieval r;
    r.preds = MatrixI64(nq, k);
    r.dists = MatrixF(nq, k);
    for (int64_t q = 0; q < nq; ++q) {
      for (int64_t j = 0; j < k; ++j) {
        r.preds(q, j) = (q * 3 + j * 7 + shift) % ndb;
        r.dists(q, j) = 0.25f * float(j) + 0.001f * float(q);
      }
    }
    return r;
  };

  MethodRecord teacher;
  teacher.name = "teacher";
  teacher.kind = "teacher";
  teacher.backbone = "resnet50";
  teacher.loss = "triplet";
  teacher.checkpoint = "/modelle/lehrer.pth";
  teacher.notes = "Lehrer — σ² frei";
  teacher.input_size = 224;
  teacher.db_mu = random_matrix(ndb, d, rng, -1.0f, 1.0f);
  teacher.q_mu = random_matrix(nq, d, rng, -1.0f, 1.0f);
  teacher.retrieval = retrieval(0);
  run.methods.push_back(teacher);

  MethodRecord stun;
  stun.name = "stun";
  stun.kind = "stun";
  stun.backbone = "resnet50";
  stun.loss = "student";
  stun.checkpoint = "ckpt.pth.tar";
  stun.notes = "日本語のメモ";
  stun.warning = "the uncertainty collapsed: ln(p90/p10) 0.0004";
  stun.input_size = 320;
  stun.db_mu = random_matrix(ndb, d, rng, -1.0f, 1.0f);
  stun.q_mu = random_matrix(nq, d, rng, -1.0f, 1.0f);
  stun.db_sigma_sq = random_matrix(ndb, d, rng, 1e-4f, 0.1f);
  stun.q_sigma_sq = random_matrix(nq, d, rng, 1e-4f, 0.1f);
  stun.retrieval = retrieval(1);
  run.methods.push_back(stun);

  TrainingCurves curves;
  curves.name = "stun";
  curves.series = {{"epoch", {1, 2, 3, 4}},
                   {"loss", {0.9, 0.5, 0.31, 0.25}},
                   {"recall@1", {0.41, 0.62, 0.70, 0.71}},
                   {"sigma_sq_mean", {0.05, 0.04, 0.035, 0.033}}};
  run.training.push_back(curves);
  TrainingCurves teacher_curves;
  teacher_curves.name = "teacher";
  teacher_curves.series = {{"epoch", {1, 2}}, {"loss", {1.5, 1.25}}};
  run.training.push_back(teacher_curves);
  return run;
}

template <class T>
inline bool same(const Matrix<T>& a, const Matrix<T>& b) {
  return a.rows == b.rows && a.cols == b.cols && a.data == b.data;
}

// Compares everything a run file stores; descriptors only when `descriptors`.
inline void compare_runs(const RunFile& got, const RunFile& want, bool descriptors) {
  QCOMPARE(got.created, want.created);
  QCOMPARE(got.tool, want.tool);
  QCOMPARE(got.dataset.name, want.dataset.name);
  QCOMPARE(got.dataset.split, want.dataset.split);
  QCOMPARE(got.dataset.db_root, want.dataset.db_root);
  QCOMPARE(got.dataset.q_root, want.dataset.q_root);
  QVERIFY(got.dataset.db_images == want.dataset.db_images);
  QVERIFY(got.dataset.q_images == want.dataset.q_images);
  QVERIFY(same(got.dataset.utm_db, want.dataset.utm_db));
  QVERIFY(same(got.dataset.utm_q, want.dataset.utm_q));
  QCOMPARE(got.dataset.pos_dist_thr, want.dataset.pos_dist_thr);
  QCOMPARE(got.dataset.pos_dist_sq_thr, want.dataset.pos_dist_sq_thr);
  QCOMPARE(got.dataset.non_triv_pos_dist_sq_thr, want.dataset.non_triv_pos_dist_sq_thr);
  QCOMPARE(got.radius_m, want.radius_m);
  QVERIFY(got.positives.offsets == want.positives.offsets);
  QVERIFY(got.positives.indices == want.positives.indices);
  QCOMPARE(got.methods.size(), want.methods.size());
  for (size_t i = 0; i < want.methods.size(); ++i) {
    const MethodRecord& g = got.methods[i];
    const MethodRecord& w = want.methods[i];
    QCOMPARE(g.name, w.name);
    QCOMPARE(g.kind, w.kind);
    QCOMPARE(g.backbone, w.backbone);
    QCOMPARE(g.loss, w.loss);
    QCOMPARE(g.checkpoint, w.checkpoint);
    QCOMPARE(g.notes, w.notes);
    QCOMPARE(g.warning, w.warning);  // empty for the teacher: no attribute written
    QCOMPARE(g.input_size, w.input_size);
    QCOMPARE(g.dim, w.db_mu.cols);
    QCOMPARE(g.sigma_dim, w.q_sigma_sq.cols);
    QVERIFY(same(g.retrieval.preds, w.retrieval.preds));
    QVERIFY(same(g.retrieval.dists, w.retrieval.dists));
    if (descriptors) {
      QVERIFY(same(g.db_mu, w.db_mu));
      QVERIFY(same(g.q_mu, w.q_mu));
      QCOMPARE(g.db_sigma_sq.cols, w.db_sigma_sq.cols);
      QCOMPARE(g.q_sigma_sq.cols, w.q_sigma_sq.cols);
      if (w.db_sigma_sq.cols > 0) QVERIFY(same(g.db_sigma_sq, w.db_sigma_sq));
      if (w.q_sigma_sq.cols > 0) QVERIFY(same(g.q_sigma_sq, w.q_sigma_sq));
    } else {
      QVERIFY(g.db_mu.data.empty() && g.q_mu.data.empty());
      QVERIFY(g.db_sigma_sq.data.empty() && g.q_sigma_sq.data.empty());
    }
  }
  QCOMPARE(got.training.size(), want.training.size());
  for (size_t i = 0; i < want.training.size(); ++i) {
    QCOMPARE(got.training[i].name, want.training[i].name);
    QVERIFY(got.training[i].series == want.training[i].series);
  }
}

}  // namespace stun::testing
