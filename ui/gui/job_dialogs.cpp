#include "ui/gui/job_dialogs.h"

#include <QCheckBox>
#include <QComboBox>
#include <QDialogButtonBox>
#include <QDir>
#include <QDoubleSpinBox>
#include <QFileDialog>
#include <QFormLayout>
#include <QHBoxLayout>
#include <QLabel>
#include <QLineEdit>
#include <QPushButton>
#include <QSpinBox>
#include <QVBoxLayout>

#include <exception>
#include <map>

#include "core/io/msls.h"
#include "core/util/options.h"
#include "ui/charts/style.h"

namespace stun::ui {
namespace {

QDialogButtonBox* ok_cancel(QDialog* dialog) {
  auto* buttons = new QDialogButtonBox(QDialogButtonBox::Ok | QDialogButtonBox::Cancel);
  QObject::connect(buttons, &QDialogButtonBox::accepted, dialog, &QDialog::accept);
  QObject::connect(buttons, &QDialogButtonBox::rejected, dialog, &QDialog::reject);
  return buttons;
}

}  // namespace

EmbedOptionsDialog::EmbedOptionsDialog(const EmbedRequest& request, QWidget* parent)
    : QDialog(parent),
      request_(request),
      methods_(new QLabel),
      passes_(new QSpinBox),
      mls_(new QCheckBox(tr("also rank PFE models by the mutual likelihood score"))),
      cities_(new QLineEdit),
      panoramas_(new QCheckBox(tr("keep the panoramas (raw.csv pano = True)"))) {
  setWindowTitle(tr("Embedding"));
  methods_->setObjectName("embed_methods");
  methods_->setTextFormat(Qt::RichText);
  // The range and the tooltips from the one description of the embedding
  // options (core/jobs/embed_job.h), which `stun embed` parses into.
  EmbedRequest defaults;
  OptionDocs docs;
  describe_embed_request(defaults, docs);
  const OptionDoc& passes = docs.at("mc-passes").doc;
  passes_->setObjectName("embed_mc_passes");
  passes_->setRange(int(passes.min.value_or(1)), int(passes.max.value_or(1000)));
  passes_->setValue(request.mc_passes);
  passes_->setToolTip(QString::fromStdString(passes.help));
  mls_->setObjectName("embed_pfe_mls");
  mls_->setChecked(request.pfe_by_mls);
  connect(mls_, &QCheckBox::toggled, this, &EmbedOptionsDialog::refresh);
  auto* form = new QFormLayout;
  form->addRow(tr("MC Dropout passes"), passes_);
  form->addRow(QString(), mls_);
  // An MSLS folder: which cities, and whether panoramas count (rows hidden
  // for a structure file).
  cities_->setObjectName("embed_cities");
  panoramas_->setObjectName("embed_keep_panoramas");
  panoramas_->setToolTip(QString::fromStdString(docs.at("keep-panoramas").doc.help));
  form->addRow(tr("MSLS cities"), cities_);
  form->addRow(QString(), panoramas_);
  const bool msls = is_msls_folder(request.structure);
  form->setRowVisible(cities_, msls);
  form->setRowVisible(panoramas_, msls);
  if (msls) {
    QString all;
    try {
      for (const auto& c : scan_msls(request.structure).train_val)
        all += (all.isEmpty() ? "" : ",") + QString::fromStdString(c);
    } catch (const std::exception&) {
      all = tr("(none found)");
    }
    cities_->setPlaceholderText(tr("every train_val city: %1").arg(all));
    QString given;
    for (const auto& c : request.cities)
      given += (given.isEmpty() ? "" : ",") + QString::fromStdString(c);
    cities_->setText(given);
    cities_->setToolTip(
        tr("Comma-separated MSLS cities. Each is ranked against its own database; the run "
           "pools them, and the overview shows each city alone."));
    panoramas_->setChecked(request.keep_panoramas);
  }
  auto* layout = new QVBoxLayout(this);
  layout->addWidget(methods_);
  layout->addLayout(form);
  layout->addWidget(ok_cancel(this));
  refresh();
}

EmbedRequest EmbedOptionsDialog::request() const {
  EmbedRequest r = request_;
  r.mc_passes = passes_->value();
  r.pfe_by_mls = mls_->isChecked();
  if (is_msls_folder(r.structure)) {
    r.cities = split_city_list(cities_->text().toStdString());
    r.keep_panoramas = panoramas_->isChecked();
  }
  return r;
}

void EmbedOptionsDialog::refresh() {
  QString text = tr("<b>Methods of the run file</b><table>");
  bool any_mc = false;
  try {
    for (const PlannedMethod& m : plan_embedding(request())) {
      any_mc = any_mc || m.kind == "mc_dropout";
      text += QString("<tr><td>%1</td><td>&nbsp;%2</td><td>&nbsp;%3</td></tr>")
                  .arg(shown_text(m.name).toHtmlEscaped(),
                       shown_text(m.kind.empty() ? "?" : m.kind).toHtmlEscaped(),
                       QString::fromStdString(m.checkpoint.string()).toHtmlEscaped());
    }
  } catch (const std::exception& e) {
    text += "<tr><td>" + QString::fromUtf8(e.what()).toHtmlEscaped() + "</td></tr>";
  }
  methods_->setText(text + "</table>");
  passes_->setEnabled(any_mc);
}

TrainDialog::TrainDialog(QWidget* parent, bool run_open)
    : QDialog(parent),
      method_(new QComboBox),
      data_(new QLineEdit),
      teacher_(new QLineEdit),
      out_(new QLineEdit),
      preset_(new QComboBox),
      loss_(new QComboBox),
      epochs_(new QSpinBox),
      resume_(new QCheckBox(tr("resume from the output folder's last.pt"))),
      add_(new QCheckBox(tr("add the result to the open run when training ends"))) {
  setWindowTitle(tr("Train a model"));
  // Defaults, choices, ranges and tooltips from the one description of the
  // training options (core/jobs/train_job.h), which the CLI parses into.
  TrainRequest defaults;
  OptionDocs docs;
  describe_train_request("gui", defaults, docs);
  auto tip = [&docs](QWidget* w, const char* option) {
    w->setToolTip(QString::fromStdString(docs.at(option).doc.help));
  };
  auto choices = [&docs](QComboBox* box, const char* option, const std::string& current) {
    for (const std::string& c : docs.at(option).doc.choices)
      box->addItem(QString::fromStdString(c));
    box->setCurrentText(QString::fromStdString(current));
  };
  method_->setObjectName("train_method");
  const std::map<std::string, QString> labels{{"teacher", tr("teacher (metric learning)")},
                                              {"student", tr("STUN student (from a teacher)")},
                                              {"mc_dropout", tr("MC Dropout baseline")},
                                              {"btl", tr("BTL baseline (Bayesian triplet loss)")},
                                              {"pfe", tr("PFE baseline (from a teacher)")}};
  for (const std::string& m : docs.at("method").doc.choices) {
    const auto label = labels.find(m);
    method_->addItem(label == labels.end() ? shown_text(m) : label->second,
                     QString::fromStdString(m));
  }
  method_->setCurrentIndex(method_->findData(QString::fromStdString(defaults.method)));
  tip(method_, "method");
  data_->setObjectName("train_data");
  data_->setPlaceholderText(tr("dataset folder (structure/, database/, queries/)"));
  tip(data_, "data");
  auto* browse = new QPushButton(tr("Browse..."));
  connect(browse, &QPushButton::clicked, this, [this] {
    const QString d = QFileDialog::getExistingDirectory(this, tr("Dataset folder"));
    if (!d.isEmpty()) data_->setText(d);
  });
  auto* data_row = new QHBoxLayout;
  data_row->addWidget(data_, 1);
  data_row->addWidget(browse);
  teacher_->setObjectName("train_teacher");
  teacher_->setPlaceholderText(tr("the trained teacher's best.pt"));
  tip(teacher_, "teacher");
  auto* browse_teacher = new QPushButton(tr("Browse..."));
  connect(browse_teacher, &QPushButton::clicked, this, [this] {
    const QString f = QFileDialog::getOpenFileName(this, tr("Teacher checkpoint"), {},
                                                   tr("Checkpoints (*.pt *.pth)"));
    if (!f.isEmpty()) teacher_->setText(f);
  });
  auto* teacher_row = new QHBoxLayout;
  teacher_row->addWidget(teacher_, 1);
  teacher_row->addWidget(browse_teacher);
  out_->setObjectName("train_out");
  tip(out_, "out");
  preset_->setObjectName("train_preset");
  choices(preset_, "preset", defaults.preset);
  tip(preset_, "preset");
  loss_->setObjectName("train_loss");
  choices(loss_, "loss", defaults.loss);
  tip(loss_, "loss");
  epochs_->setObjectName("train_epochs");
  epochs_->setRange(int(docs.at("epochs").doc.min.value_or(0)), 1000);
  epochs_->setValue(int(defaults.epochs));
  epochs_->setSpecialValueText(tr("the preset's"));
  tip(epochs_, "epochs");
  resume_->setObjectName("train_resume");
  resume_->setChecked(defaults.resume);
  tip(resume_, "resume");
  add_->setObjectName("train_add_to_run");
  add_->setEnabled(run_open);
  add_->setToolTip(run_open ? tr("Embed the open run's images with the best checkpoint and add "
                                 "it to the run file as a new method")
                            : tr("Open a run file first"));
  auto* form = new QFormLayout;
  form->addRow(tr("train"), method_);
  form->addRow(tr("dataset"), data_row);
  form->addRow(tr("teacher"), teacher_row);
  form->addRow(tr("output folder"), out_);
  form->addRow(tr("preset"), preset_);
  form->addRow(tr("loss"), loss_);
  form->addRow(tr("epochs"), epochs_);
  form->addRow(QString(), resume_);
  form->addRow(QString(), add_);
  auto* layout = new QVBoxLayout(this);
  layout->addLayout(form);
  layout->addWidget(ok_cancel(this));
  connect(method_, &QComboBox::currentIndexChanged, this, &TrainDialog::method_changed);
  method_changed();
  resize(600, sizeHint().height());
}

void TrainDialog::method_changed() {
  const std::string m = method_->currentData().toString().toStdString();
  const bool from_teacher = m == "student" || m == "pfe";
  teacher_->setEnabled(from_teacher);
  // The loss is the teacher loop's; BTL has its own, the student and PFE theirs.
  loss_->setEnabled(m == "teacher" || m == "mc_dropout");
  // The output folder follows the method unless the user typed one.
  const QString out = QDir::homePath() + "/stun-" + QString::fromStdString(m);
  if (out_->text().isEmpty() || out_->text() == default_out_) out_->setText(out);
  default_out_ = out;
}

bool TrainDialog::add_to_run() const { return add_->isEnabled() && add_->isChecked(); }

TrainRequest TrainDialog::request() const {
  TrainRequest r;
  r.method = method_->currentData().toString().toStdString();
  r.data = data_->text().toStdString();
  if (teacher_->isEnabled()) r.teacher = teacher_->text().toStdString();
  r.out_dir = out_->text().toStdString();
  r.preset = preset_->currentText().toStdString();
  r.loss = loss_->currentText().toStdString();
  r.epochs = epochs_->value();
  r.resume = resume_->isChecked();
  return r;
}

VerifyDialog::VerifyDialog(const std::vector<std::pair<std::string, int64_t>>& methods,
                           QWidget* parent)
    : QDialog(parent),
      methods_(methods),
      method_(new QComboBox),
      k_(new QSpinBox),
      features_(new QComboBox),
      max_features_(new QSpinBox),
      upscale_(new QDoubleSpinBox),
      model_(new QComboBox),
      ratio_(new QDoubleSpinBox),
      threshold_(new QDoubleSpinBox) {
  setWindowTitle(tr("Verify matches with local features"));
  // Defaults, choices, ranges and tooltips from the one description of the
  // options (core/jobs/verify_job.h), which `stun verify` parses into.
  VerifyRequest defaults;
  OptionDocs docs;
  defaults.describe(docs);
  auto setup_int = [&docs](QSpinBox* box, const char* option, int value) {
    const OptionDoc& d = docs.at(option).doc;
    box->setObjectName(QString("verify_") + option);
    box->setRange(int(d.min.value_or(0)), int(d.max.value_or(1e9)));
    box->setValue(value);
    box->setToolTip(QString::fromStdString(d.help));
  };
  auto setup_real = [&docs](QDoubleSpinBox* box, const char* option, double value, int decimals) {
    const OptionDoc& d = docs.at(option).doc;
    box->setObjectName(QString("verify_") + option);
    box->setDecimals(decimals);
    box->setRange(d.min.value_or(0), d.max.value_or(1e9));
    box->setSingleStep(decimals > 1 ? 0.05 : 0.5);
    box->setValue(value);
    box->setToolTip(QString::fromStdString(d.help));
  };
  auto setup_choice = [&docs](QComboBox* box, const char* option, const std::string& value) {
    const OptionDoc& d = docs.at(option).doc;
    box->setObjectName(QString("verify_") + option);
    for (const std::string& c : d.choices) box->addItem(QString::fromStdString(c));
    box->setCurrentText(QString::fromStdString(value));
    box->setToolTip(QString::fromStdString(d.help));
  };
  method_->setObjectName("verify_method");
  method_->setToolTip(QString::fromStdString(docs.at("method").doc.help));
  for (const auto& [name, k] : methods_)
    method_->addItem(shown_text(name), QString::fromStdString(name));
  const int teacher = method_->findData(QString::fromStdString(defaults.method));
  if (teacher >= 0) method_->setCurrentIndex(teacher);
  setup_int(k_, "k", int(defaults.k));
  setup_choice(features_, "features", defaults.features);
  setup_int(max_features_, "max-features", defaults.max_features);
  setup_real(upscale_, "upscale", defaults.upscale, 2);
  setup_choice(model_, "model", defaults.model);
  setup_real(ratio_, "ratio", defaults.ratio, 2);
  setup_real(threshold_, "threshold", defaults.threshold_px, 1);
  auto* form = new QFormLayout;
  form->addRow(tr("method"), method_);
  form->addRow(tr("matches per query (k)"), k_);
  form->addRow(tr("local features"), features_);
  form->addRow(tr("features per image at most"), max_features_);
  form->addRow(tr("upscale images by"), upscale_);
  form->addRow(tr("geometric model"), model_);
  form->addRow(tr("ratio test"), ratio_);
  form->addRow(tr("inlier threshold (px)"), threshold_);
  auto* note = new QLabel(
      tr("The inlier counts are stored in the run file; the methods METHOD:inliers and "
         "METHOD:rerank appear when it is opened again. Features are cached beside the run, "
         "so a cancelled job resumes."));
  note->setWordWrap(true);
  auto* layout = new QVBoxLayout(this);
  layout->addLayout(form);
  layout->addWidget(note);
  layout->addWidget(ok_cancel(this));
  connect(method_, &QComboBox::currentIndexChanged, this, &VerifyDialog::method_changed);
  method_changed();
  resize(520, sizeHint().height());
}

void VerifyDialog::method_changed() {
  const int i = method_->currentIndex();
  if (i < 0 || size_t(i) >= methods_.size()) return;
  const int64_t big_k = methods_[size_t(i)].second;
  const int keep = k_->value();
  k_->setMaximum(int(std::max<int64_t>(1, big_k)));
  k_->setValue(std::min(keep, k_->maximum()));
}

VerifyRequest VerifyDialog::request() const {
  VerifyRequest r;
  r.method = method_->currentData().toString().toStdString();
  r.k = k_->value();
  r.features = features_->currentText().toStdString();
  r.max_features = max_features_->value();
  r.upscale = upscale_->value();
  r.model = model_->currentText().toStdString();
  r.ratio = ratio_->value();
  r.threshold_px = threshold_->value();
  return r;
}

}  // namespace stun::ui
