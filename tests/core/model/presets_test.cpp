// Presets: the paper's values (docs/method.md "Presets"), the CPU presets' backbones and
// sizes, JSON round trip, overrides and their errors.

#include <QtTest>

#include "core/model/presets.h"
#include "core/util/error.h"

using namespace stun;

class PresetsTest : public QObject {
  Q_OBJECT
 private slots:
  void paperIsMethodMd() {
    const Preset p = preset_by_name("paper");
    QCOMPARE(p.backbone, std::string("resnet50"));
    QCOMPARE(p.input_size, 200);
    QCOMPARE(p.learning_rate, 1e-5);
    QCOMPARE(p.lr_decay, 0.99);
    QCOMPARE(p.weight_decay, 1e-3);
    QCOMPARE(p.batch_size, 8);
    QCOMPARE(p.early_stopping_patience, 10);
    QCOMPARE(p.mining_random_negatives, 1000);
    QCOMPARE(p.mining_nearest, 100);
    QCOMPARE(p.negatives_per_tuple, 10);
    QVERIFY(p.margin <= 0);  // the loss's own margin
  }

  void cpuPresets() {
    const Preset cpu = preset_by_name("cpu");
    QCOMPARE(cpu.backbone, std::string("small"));
    QCOMPARE(cpu.input_size, 64);
    QCOMPARE(cpu.negatives_per_tuple, 4);
    QCOMPARE(cpu.tuples_per_epoch, 0);  // every mined tuple
    const Preset tiny = preset_by_name("tiny");
    QCOMPARE(tiny.backbone, std::string("small"));
    QCOMPARE(tiny.input_size, 64);
    QVERIFY(tiny.epochs <= 3);
    QCOMPARE(presets().size(), size_t(3));
    for (const Preset& p : presets()) validate(p);
    QVERIFY_THROWS_EXCEPTION(StunError, preset_by_name("huge"));
  }

  void jsonRoundTrip() {
    const Preset p = preset_by_name("cpu");
    const nlohmann::ordered_json j = to_json(p);
    QCOMPARE(j.begin().key(), std::string("name"));  // declaration order
    QCOMPARE(j["learning_rate"].get<double>(), p.learning_rate);
    QCOMPARE(j["input_size"].get<int>(), 64);
    const Preset q = preset_from_json(nlohmann::json::parse(j.dump()));
    QCOMPARE(to_json(q).dump(), j.dump());

    // Missing keys keep the base's values.
    const Preset r = preset_from_json(nlohmann::json{{"epochs", 3}}, preset_by_name("paper"));
    QCOMPARE(r.epochs, 3);
    QCOMPARE(r.backbone, std::string("resnet50"));

    QVERIFY_THROWS_EXCEPTION(StunError, preset_from_json(nlohmann::json{{"epochz", 3}}));
    QVERIFY_THROWS_EXCEPTION(StunError, preset_from_json(nlohmann::json{{"epochs", "3"}}));
    QVERIFY_THROWS_EXCEPTION(StunError, preset_from_json(nlohmann::json{{"epochs", 2.5}}));
    QVERIFY_THROWS_EXCEPTION(StunError, preset_from_json(nlohmann::json::array()));
  }

  void overrides_data() {
    QTest::addColumn<QString>("field");
    QTest::addColumn<QString>("value");
    QTest::addColumn<bool>("ok");
    QTest::newRow("rate") << "learning_rate"
                          << "3e-4" << true;
    QTest::newRow("size") << "input_size"
                          << "96" << true;
    QTest::newRow("backbone") << "backbone"
                              << "resnet18" << true;
    QTest::newRow("unknown field") << "lr"
                                   << "1" << false;
    QTest::newRow("not a number") << "epochs"
                                  << "ten" << false;
    QTest::newRow("trailing junk") << "epochs"
                                   << "10x" << false;
    QTest::newRow("fraction for int") << "epochs"
                                      << "2.5" << false;
    QTest::newRow("out of range") << "batch_size"
                                  << "0" << false;
    QTest::newRow("negative rate") << "learning_rate"
                                   << "-1" << false;
    QTest::newRow("unknown backbone") << "backbone"
                                      << "vgg" << false;
  }
  void overrides() {
    QFETCH(QString, field);
    QFETCH(QString, value);
    QFETCH(bool, ok);
    Preset p = preset_by_name("tiny");
    const std::string before = to_json(p).dump();
    if (!ok) {
      QVERIFY_THROWS_EXCEPTION(StunError,
                               apply_override(p, field.toStdString(), value.toStdString()));
      QCOMPARE(to_json(p).dump(), before);  // unchanged on error
      return;
    }
    apply_override(p, field.toStdString(), value.toStdString());
    const nlohmann::ordered_json j = to_json(p);
    if (j[field.toStdString()].is_string())
      QCOMPARE(QString::fromStdString(j[field.toStdString()].get<std::string>()), value);
    else
      QCOMPARE(j[field.toStdString()].get<double>(), value.toDouble());
  }
};

QTEST_APPLESS_MAIN(PresetsTest)
#include "presets_test.moc"
