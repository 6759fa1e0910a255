#include "ui/gui/start_page.h"

#include <QHBoxLayout>
#include <QLabel>
#include <QPushButton>
#include <QVBoxLayout>

#include "ui/gui/resources.h"

namespace stun::ui {

StartPage::StartPage(QWidget* parent) : QWidget(parent), recent_(new QLabel) {
  setObjectName("start_page");
  auto* layout = new QVBoxLayout(this);
  layout->setContentsMargins(60, 50, 60, 50);
  layout->setSpacing(14);
  auto* icon = new QLabel;
  icon->setObjectName("start_icon");
  icon->setPixmap(application_icon().pixmap(64, 64));
  auto* title = new QLabel(tr("STUN Studio"));
  title->setObjectName("start_title");
  auto* subtitle = new QLabel(
      tr("Uncertainty-aware visual place recognition: open a run file and see which matches "
         "to trust."));
  subtitle->setObjectName("start_subtitle");
  auto* words = new QVBoxLayout;
  words->addWidget(title);
  words->addWidget(subtitle);
  auto* head = new QHBoxLayout;
  head->setSpacing(16);
  head->addWidget(icon);
  head->addLayout(words, 1);
  layout->addLayout(head);
  layout->addSpacing(6);
  auto add_button = [&](const QString& text, const QString& detail, auto signal) {
    auto* b = new QPushButton(text);
    b->setProperty("role", "start");
    b->setMinimumHeight(40);
    b->setFixedWidth(300);
    connect(b, &QPushButton::clicked, this, signal);
    auto* row = new QHBoxLayout;
    row->addWidget(b);
    auto* d = new QLabel(detail);
    d->setProperty("role", "detail");
    d->setWordWrap(true);
    row->addWidget(d, 1);
    layout->addLayout(row);
  };
  add_button(tr("Open run file..."),
             tr("A run file (.h5) from 'stun embed', 'stun eval --out' or 'stun demo'. "
                "You can also drop one on this window."),
             &StartPage::open_requested);
  add_button(tr("Embed dataset + checkpoints..."),
             tr("Embed a dataset split (its structure .mat) with one or more trained models "
                "into a new run file, in the background."),
             &StartPage::embed_requested);
  add_button(tr("Train a model..."),
             tr("A teacher, a STUN student, or the MC Dropout, BTL and PFE baselines on a "
                "dataset folder (e.g. from 'stun synth'), with live curves in the Training "
                "view; Cancel stops cleanly after writing last.pt, and training resumes."),
             &StartPage::train_requested);
  add_button(tr("Run the demo"),
             tr("The 'stun demo' pipeline in the background (synthetic city, teacher, STUN "
                "student, run file, metrics), then opens its run file."),
             &StartPage::demo_requested);
  recent_->setObjectName("start_recent");
  recent_->setTextFormat(Qt::RichText);
  recent_->setOpenExternalLinks(false);
  connect(recent_, &QLabel::linkActivated, this, &StartPage::recent_activated);
  layout->addSpacing(10);
  layout->addWidget(recent_);
  layout->addStretch(1);
}

void StartPage::set_recent(const QStringList& files) {
  QString html;
  if (!files.isEmpty()) {
    html = tr("<b>Recent run files</b><br>");
    for (const QString& p : files)
      html += "<a href=\"" + p.toHtmlEscaped() + "\">" + p.toHtmlEscaped() + "</a><br>";
  }
  recent_->setText(html);
}

}  // namespace stun::ui
