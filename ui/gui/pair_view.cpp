#include "ui/gui/pair_view.h"

#include <QDialog>
#include <QDockWidget>
#include <QHBoxLayout>
#include <QKeyEvent>
#include <QLabel>
#include <QMainWindow>
#include <QPainter>
#include <QPushButton>
#include <QScrollArea>
#include <QSettings>
#include <QSpinBox>
#include <QVBoxLayout>

#include <cmath>

#include "core/jobs/figure_data.h"
#include "ui/charts/style.h"
#include "ui/gui/image_cache.h"
#include "ui/gui/match_window.h"
#include "ui/gui/message.h"
#include "ui/gui/query_selection.h"
#include "ui/gui/session.h"
#include "ui/gui/view_state.h"

namespace stun::ui {
namespace {

constexpr int kImageSide = 150;
constexpr int kCaptionHeight = 58;

}  // namespace

PairTile::PairTile(QString path, QColor border, QString caption, QWidget* parent)
    : QWidget(parent), path_(std::move(path)), border_(border), caption_(std::move(caption)) {
  setToolTip(path_ + "\n" + tr("double-click: full resolution"));
  setSizePolicy(QSizePolicy::Fixed, QSizePolicy::Fixed);
}

QSize PairTile::sizeHint() const {
  return {kImageSide + 2 * kBorder, kImageSide + 2 * kBorder + kCaptionHeight};
}

void PairTile::set_image(const QImage& image) {
  image_ = image;
  missing_ = false;
  update();
}

void PairTile::set_missing() {
  missing_ = true;
  update();
}

void PairTile::paintEvent(QPaintEvent*) {
  QPainter p(this);
  p.setRenderHint(QPainter::Antialiasing, false);
  const QRect frame(0, 0, kImageSide + 2 * kBorder, kImageSide + 2 * kBorder);
  p.fillRect(rect(), palette().window());
  p.fillRect(frame, border_);
  const QRect inner = frame.adjusted(kBorder, kBorder, -kBorder, -kBorder);
  p.fillRect(inner, QColor(238, 238, 238));
  if (!image_.isNull()) {
    const QImage scaled =
        image_.scaled(inner.size(), Qt::KeepAspectRatio, Qt::SmoothTransformation);
    p.drawImage(inner.center() - QPoint(scaled.width() / 2, scaled.height() / 2) + QPoint(1, 1),
                scaled);
  } else {
    // Placeholder: a crossed box, "missing" when the file is not there.
    p.setPen(QPen(QColor(170, 170, 170), 1, Qt::DashLine));
    p.drawLine(inner.topLeft(), inner.bottomRight());
    p.drawLine(inner.topRight(), inner.bottomLeft());
    p.setPen(kInkColour);
    p.drawText(inner, Qt::AlignCenter, missing_ ? tr("image missing") : tr("loading..."));
  }
  p.setPen(palette().color(QPalette::WindowText));
  p.drawText(QRect(0, frame.bottom() + 4, width(), kCaptionHeight - 4),
             Qt::AlignHCenter | Qt::AlignTop | Qt::TextWordWrap, caption_);
}

void PairTile::mouseDoubleClickEvent(QMouseEvent*) { emit open_full(path_); }

PairView::PairView(ImageCache* cache, QWidget* parent)
    : QWidget(parent), cache_(cache), k_(new QSpinBox), header_(new QLabel) {
  setFocusPolicy(Qt::StrongFocus);
  auto* top = new QHBoxLayout;
  top->addWidget(header_, 1);
  top->addWidget(new QLabel(tr("matches k:")));
  k_->setRange(1, 10);
  k_->setValue(5);
  k_->setToolTip(tr("Number of retrieved images shown beside the query"));
  top->addWidget(k_);
  auto* export_button = new QPushButton(tr("Export..."));
  export_button->setObjectName("pair_export");
  export_button->setToolTip(
      tr("Write one image per selected query (the current one when none is selected): the "
         "query beside its top-k matches, as stun export pairs"));
  connect(export_button, &QPushButton::clicked, this, &PairView::export_requested);
  auto* matches_button = new QPushButton(tr("Matches..."));
  matches_button->setObjectName("pair_matches");
  matches_button->setToolTip(
      tr("The local-feature matches between the query and its top-1 (SIFT, the fit's inliers "
         "as lines), with the settings of the run's verification"));
  connect(matches_button, &QPushButton::clicked, this, [this] { open_matches(1); });
  top->addWidget(matches_button);
  top->addWidget(export_button);
  row_ = new QHBoxLayout;
  row_->setSpacing(10);
  row_->addStretch(1);
  second_row_ = new QHBoxLayout;
  second_row_->setSpacing(10);
  second_label_ = new QLabel;
  second_label_->setObjectName("pair_second_label");
  second_label_->setFixedSize(kImageSide + 2 * PairTile::kBorder,
                              kImageSide + 2 * PairTile::kBorder + kCaptionHeight);
  second_label_->setAlignment(Qt::AlignCenter);
  second_label_->setWordWrap(true);
  second_label_->hide();
  second_row_->addWidget(second_label_);
  second_row_->addStretch(1);
  auto* strip = new QWidget;
  auto* rows = new QVBoxLayout(strip);
  rows->setContentsMargins(0, 0, 0, 0);
  rows->addLayout(row_);
  rows->addLayout(second_row_);
  rows->addStretch(1);
  auto* scroll = new QScrollArea;
  scroll_ = scroll;
  scroll->setWidget(strip);
  scroll->setWidgetResizable(true);
  scroll->setFrameShape(QFrame::NoFrame);
  scroll->setMinimumHeight(kImageSide + 2 * PairTile::kBorder + kCaptionHeight + 24);
  auto* layout = new QVBoxLayout(this);
  layout->addLayout(top);
  layout->addWidget(scroll, 1);
  connect(k_, &QSpinBox::valueChanged, this, [this](int k) {
    rebuild();
    emit k_changed(k);
  });
  if (cache_) {
    connect(cache_, &ImageCache::loaded, this, &PairView::image_arrived);
    connect(cache_, &ImageCache::failed, this, &PairView::image_failed);
  }
  rebuild();
}

void PairView::attach(const ViewContext& c) {
  if (!cache_) {
    cache_ = c.images;
    connect(cache_, &ImageCache::loaded, this, &PairView::image_arrived);
    connect(cache_, &ImageCache::failed, this, &PairView::image_failed);
  }
  ViewState* state = c.state;
  QuerySelection* selection = c.selection;
  observe(selection);
  connect(state, &ViewState::detaching, this, [this] { set_session(nullptr, -1); });
  connect(state, &ViewState::session_changed, this,
          [this, state] { set_session(state->session(), -1); });
  connect(state, &ViewState::method_changed, this, [this](int method) {
    if (session_ && method >= 0) {
      const int kmax = int(session_->methods[size_t(method)].record->retrieval.k());
      k_->setMaximum(std::max(1, kmax));
    }
    set_method(method);
  });
  connect(state, &ViewState::second_changed, this, [this](int second) {
    const bool had_row = second_ >= 0 && second_ != method_;
    set_second(second);
    // Room for the second row when it appears.
    auto* dock = qobject_cast<QDockWidget*>(parentWidget());
    auto* window = dock ? qobject_cast<QMainWindow*>(dock->parentWidget()) : nullptr;
    if (window && second_ >= 0 && second_ != method_ && !had_row)
      window->resizeDocks({dock}, {std::max(dock->height(), preferred_height())}, Qt::Vertical);
  });
  connect(this, &PairView::k_changed, state, &ViewState::set_k);
  connect(state, &ViewState::k_changed, this, &PairView::set_k);
  state->set_k(k());
  connect(this, &PairView::step, selection, &QuerySelection::request_step);
  connect(this, &PairView::export_requested, state, &ViewState::export_matches_requested);
}

void PairView::save_settings(QSettings& settings) const { settings.setValue("k", k()); }

void PairView::restore_settings(const QSettings& settings) {
  set_k(settings.value("k", 5).toInt());
}

View* make_pair_view() { return new PairView; }

void PairView::set_session(const Session* session, int method) {
  if (session != session_) emit session_going();
  session_ = session;
  method_ = method;
  query_ = -1;
  if (session_ && method_ >= 0) {
    const int kmax = int(session_->methods[size_t(method_)].record->retrieval.k());
    k_->setMaximum(std::max(1, kmax));
  }
  rebuild();
}

void PairView::set_method(int method) {
  method_ = method;
  rebuild();
}

int PairView::preferred_height() const {
  const int rows = second_ >= 0 && second_ != method_ ? 2 : 1;
  return rows * (kImageSide + 2 * PairTile::kBorder + kCaptionHeight + 10) +
         header_->sizeHint().height() + 40;
}

void PairView::set_second(int method) {
  second_ = method;
  rebuild();
}

void PairView::observe(const QuerySelection* selection) {
  if (selection_) disconnect(selection_, nullptr, this, nullptr);
  selection_ = selection;
  if (selection_) connect(selection_, &QuerySelection::current_changed, this, &PairView::set_query);
}

void PairView::set_query(int64_t query) {
  if (query == query_) return;
  query_ = query;
  rebuild();
}

void PairView::set_k(int k) { k_->setValue(k); }
int PairView::k() const { return k_->value(); }

void PairView::rebuild() {
  for (PairTile* t : tiles_) delete t;
  for (PairTile* t : second_tiles_) delete t;
  tiles_.clear();
  second_tiles_.clear();
  const bool two =
      session_ && second_ >= 0 && second_ < int(session_->methods.size()) && second_ != method_;
  second_label_->setVisible(two && method_ >= 0 && query_ >= 0);
  if (!session_ || method_ < 0 || query_ < 0) {
    header_->setText(session_ ? tr("Select a query in the browser, the map or a reliability bin.")
                              : QString());
    return;
  }
  const PlaceDataset& d = session_->run.dataset;
  const MethodData& m = session_->methods[size_t(method_)];
  const Retrieval& r = m.record->retrieval;
  const int64_t q = query_;
  const bool has_u = m.eval->has_uncertainty;
  const QString u = has_u ? QString::number(m.eval->u[size_t(q)], 'g', 6) : tr("none");
  const int positives = int(session_->evaluated.positives.count(q));
  header_->setText(tr("<b>query %1</b> &nbsp; %2 &nbsp; method <b>%3</b> &nbsp; uncertainty %4 "
                      "&nbsp; %5 positives within %6 m")
                       .arg(q)
                       .arg(shown_text(d.q_images[size_t(q)]).toHtmlEscaped())
                       .arg(m.label.toHtmlEscaped())
                       .arg(u)
                       .arg(positives)
                       .arg(session_->evaluated.info.radius_m, 0, 'f', 1));
  auto add = [&](QHBoxLayout* row, QList<PairTile*>& list, const std::string& root,
                 const std::string& name, QColor border, const QString& caption) {
    const QString path = QString::fromStdString(dataset_image_path(root, name).string());
    auto* tile = new PairTile(path, border, caption);
    connect(tile, &PairTile::open_full, this, &PairView::show_full);
    const QImage img = cache_->image(path);
    if (!img.isNull())
      tile->set_image(img);
    else if (cache_->is_missing(path))
      tile->set_missing();
    row->insertWidget(row->count() - 1, tile);
    list.append(tile);
  };
  // The stored inlier count of (q, db), when the run verified the
  // method's ranking (or its base's).
  auto inliers_of = [&](const MethodRecord& rec, int64_t db) -> int64_t {
    const std::string verified = rec.is_derived() ? rec.base : rec.name;
    const VerificationRecord* v = session_->run.find_verification(verified);
    const MethodRecord* base = session_->run.find_method(verified);
    if (!v || !base) return -2;
    for (int64_t i = 0; i < v->inliers.cols; ++i)
      if (base->retrieval.preds(q, i) == db) return v->inliers(q, i);
    return -2;
  };
  auto add_matches = [&](QHBoxLayout* row, QList<PairTile*>& list, const MethodRecord& rec) {
    const Retrieval& ranking = rec.retrieval;
    const int k = std::min<int>(k_->value(), int(ranking.k()));
    for (int i = 0; i < k; ++i) {
      const int64_t db = ranking.preds(q, i);
      const bool ok = session_->evaluated.positives.contains(q, db);
      const int64_t inl = inliers_of(rec, db);
      QString caption = tr("#%1  db %2\ndistance %3\n%4 m from query")
                            .arg(i + 1)
                            .arg(db)
                            .arg(double(ranking.dists(q, i)), 0, 'f', 4)
                            .arg(metres_between(d, q, db), 0, 'f', 1);
      if (inl >= 0) caption += tr(", %1 inliers").arg(inl);
      if (inl == -1) caption += tr(", image missing");
      add(row, list, d.db_root, d.db_images[size_t(db)], ok ? kCorrectColour : kWrongColour,
          caption);
    }
  };
  add(row_, tiles_, d.q_root, d.q_images[size_t(q)], kQueryColour,
      tr("query %1\nuncertainty %2").arg(q).arg(u));
  add_matches(row_, tiles_, *m.record);
  if (two) {
    const MethodData& b = session_->methods[size_t(second_)];
    const QString ub =
        b.eval->has_uncertainty ? QString::number(b.eval->u[size_t(q)], 'g', 6) : tr("none");
    const bool culled = positives == 0;
    const bool ok = !culled && b.eval->correct[size_t(q)];
    second_label_->setText(
        tr("<b>%1</b><br>uncertainty %2<br><span style='color:%3'>top-1 %4</span>")
            .arg(b.label.toHtmlEscaped(), ub,
                 culled ? QString("#828282") : (ok ? kCorrectColour : kWrongColour).name(),
                 culled ? tr("not evaluated")
                 : ok   ? tr("right")
                        : tr("wrong")));
    add_matches(second_row_, second_tiles_, *b.record);
    header_->setText(header_->text() + tr(" &nbsp; below: <b>%1</b>").arg(b.label.toHtmlEscaped()));
  }
}

void PairView::image_arrived(const QString& path) {
  for (const QList<PairTile*>* list : {&tiles_, &second_tiles_}) {
    for (PairTile* t : *list) {
      if (t->path() == path) t->set_image(cache_->image(path));
    }
  }
}

void PairView::image_failed(const QString& path) {
  for (const QList<PairTile*>* list : {&tiles_, &second_tiles_}) {
    for (PairTile* t : *list) {
      if (t->path() == path) t->set_missing();
    }
  }
}

QDialog* show_full_image(QWidget* parent, const QString& path) {
  const QImage img = ImageCache::load_full(path);
  if (img.isNull()) {
    show_message(parent, MessageKind::Warning, QObject::tr("Image missing"),
                 QObject::tr("%1: the file is missing or cannot be decoded.").arg(path));
    return nullptr;
  }
  auto* dialog = new QDialog(parent);
  dialog->setAttribute(Qt::WA_DeleteOnClose);
  dialog->setWindowTitle(path);
  auto* label = new QLabel;
  label->setPixmap(QPixmap::fromImage(img));
  auto* scroll = new QScrollArea;
  scroll->setWidget(label);
  auto* layout = new QVBoxLayout(dialog);
  layout->addWidget(scroll);
  layout->addWidget(new QLabel(QObject::tr("%1 x %2 pixels").arg(img.width()).arg(img.height())));
  dialog->resize(std::min(img.width() + 40, 1400), std::min(img.height() + 70, 1000));
  dialog->show();
  return dialog;
}

void PairView::show_full(const QString& path) { show_full_image(this, path); }

MatchWindow* PairView::open_matches(int rank) {
  if (!session_ || method_ < 0 || query_ < 0) {
    show_message(this, MessageKind::Information, tr("Matches"),
                 tr("Select a query first (in the browser, the map or a reliability bin)."));
    return nullptr;
  }
  auto* w = new MatchWindow(*session_, method_, query_, rank, this);
  w->setAttribute(Qt::WA_DeleteOnClose);
  // The window reads the session: it goes when the session does.
  connect(this, &PairView::session_going, w, &QWidget::close);
  w->show();
  return w;
}

void PairView::keyPressEvent(QKeyEvent* event) {
  switch (event->key()) {
    case Qt::Key_Left:
    case Qt::Key_Up:
      emit step(-1);
      return;
    case Qt::Key_Right:
    case Qt::Key_Down:
      emit step(+1);
      return;
    default:
      QWidget::keyPressEvent(event);
  }
}

}  // namespace stun::ui
