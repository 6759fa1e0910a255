// Difficulty is real but learnable: on the demo preset's test split the
// raw-pixel baseline (grey 16x16 thumbnails, L2) reaches a recall@1 between
// 0.05 and 0.6. Prints the figures for every split.

#include <QTemporaryDir>
#include <QtTest>

#include "core/synth/synth_job.h"

using namespace stun;

class DemoDifficultyTest : public QObject {
  Q_OBJECT
 private slots:
  void pixelBaselineIsAboveChanceAndFarFromSolved() {
    QTemporaryDir dir;
    synth::SynthOptions o;
    o.out = dir.path().toStdString();
    o.preset = "demo";
    o.seed = 1;
    const synth::SynthSummary s = synth::run_synth(o);
    qInfo("demo preset rendered in %.1f s", s.seconds);
    for (const auto& sp : s.splits) {
      qInfo(
          "%-5s: %lld database, %lld queries (%.1f%% limited view), %.1f%% with a positive "
          "within 10 m, raw-pixel recall@1 %.3f",
          sp.name.c_str(), (long long)sp.num_db, (long long)sp.num_queries,
          100.0 * double(sp.limited_view) / double(sp.num_queries), 100.0 * sp.with_positive_10m,
          sp.pixel_recall1);
      QVERIFY(sp.with_positive_10m >= 0.9);
    }
    const auto& test = s.splits.back();
    QCOMPARE(test.name, std::string("test"));
    QVERIFY2(test.pixel_recall1 >= 0.05 && test.pixel_recall1 <= 0.6,
             qPrintable(QString::number(test.pixel_recall1)));
  }
};

QTEST_APPLESS_MAIN(DemoDifficultyTest)
#include "demo_difficulty_test.moc"
