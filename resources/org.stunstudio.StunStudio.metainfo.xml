<?xml version="1.0" encoding="UTF-8"?>
<component type="desktop-application">
  <id>org.stunstudio.StunStudio</id>
  <metadata_license>CC0-1.0</metadata_license>
  <name>STUN Studio</name>
  <summary>Train, evaluate and inspect uncertainty-aware visual place recognition</summary>
  <description>
    <p>
      STUN Studio implements STUN, self-teaching uncertainty estimation for
      visual place recognition: a teacher learns place embeddings, a student
      with a variance head learns to reproduce them and how far each image
      can be trusted. It trains and runs these models and their baselines,
      evaluates them (recall@N, mAP@N, AP, calibration error over
      uncertainty bins) and shows where a match can be trusted: query and
      top-k pairs coloured by correctness, reliability diagrams, histogram
      spread, precision-recall and query-cleaning curves, and a map.
    </p>
    <p>
      It also runs headless to write scripted reports in PNG, SVG and PDF.
    </p>
  </description>
  <launchable type="desktop-id">stun-studio.desktop</launchable>
  <provides>
    <binary>stun</binary>
  </provides>
  <content_rating type="oars-1.1"/>
  <categories>
    <category>Science</category>
  </categories>
  <releases>
    <release version="0.1.0" date="2026-12-16"/>
  </releases>
</component>
