name: mrclam6
format: mrclam
description: UTIAS MRCLAM Dataset 6, five robots with barcoded landmarks in a Vicon lab
citation: >-
  K. Y. K. Leung, Y. Halpern, T. D. Barfoot, H. H. T. Liu, "The UTIAS
  Multi-Robot Cooperative Localization and Mapping Dataset", International
  Journal of Robotics Research 30(8), 2011.
sources:
  - url: http://asrl.utias.utoronto.ca/datasets/mrclam/
    note: original distribution (University of Toronto Institute for Aerospace Studies)
robots: 5
files:
  - path: mrclam/MRCLAM_Dataset6/Barcodes.dat
    sha256: 4b4f4d9e65c452f58a6df2e02f25b5aced4300bd32cfbdb0acd8439692f09683
    url: https://raw.githubusercontent.com/ericguerrero/MUSI-lab-session-1/d1184441ea2c50fb30c2ac1e7371386c77d1f2aa/data/MRCLAM_Dataset6/Barcodes.dat
  - path: mrclam/MRCLAM_Dataset6/Landmark_Groundtruth.dat
    sha256: 8e0ecf890a1ea5607fa28332809b64660fd01b70845b4ccff1a408d79ef13ba0
    url: https://raw.githubusercontent.com/ericguerrero/MUSI-lab-session-1/d1184441ea2c50fb30c2ac1e7371386c77d1f2aa/data/MRCLAM_Dataset6/Landmark_Groundtruth.dat
  - path: mrclam/MRCLAM_Dataset6/Robot1_Odometry.dat
    sha256: 52a9cc01ffffb02842ed6f6de75c62f20a19eb87b04f5f7b0c08267f0abd2349
    url: https://raw.githubusercontent.com/ericguerrero/MUSI-lab-session-1/d1184441ea2c50fb30c2ac1e7371386c77d1f2aa/data/MRCLAM_Dataset6/Robot1_Odometry.dat
  - path: mrclam/MRCLAM_Dataset6/Robot1_Measurement.dat
    sha256: c367aef4b30a36be833f38d4bbfd8f7e4e947d17b354cbd3a68f043cc9517831
    url: https://raw.githubusercontent.com/ericguerrero/MUSI-lab-session-1/d1184441ea2c50fb30c2ac1e7371386c77d1f2aa/data/MRCLAM_Dataset6/Robot1_Measurement.dat
  - path: mrclam/MRCLAM_Dataset6/Robot1_Groundtruth.dat
    sha256: fa1ac14edf93e3fef2d976189aaf88096a5156a7d24ae938b22ba0f17a115590
    url: https://raw.githubusercontent.com/ericguerrero/MUSI-lab-session-1/d1184441ea2c50fb30c2ac1e7371386c77d1f2aa/data/MRCLAM_Dataset6/Robot1_Groundtruth.dat
  - path: mrclam/MRCLAM_Dataset6/Robot2_Odometry.dat
    sha256: 0d844fe0d20ec84b748cd4ae00cc968c8084260b9c8f5d724e2f6be4a77b00e7
    url: https://raw.githubusercontent.com/ericguerrero/MUSI-lab-session-1/d1184441ea2c50fb30c2ac1e7371386c77d1f2aa/data/MRCLAM_Dataset6/Robot2_Odometry.dat
  - path: mrclam/MRCLAM_Dataset6/Robot2_Measurement.dat
    sha256: d051673a69aa80bb9236aee84ecd6940ca62cd10ffe74ea19ceb9eb3a9b9ccd7
    url: https://raw.githubusercontent.com/ericguerrero/MUSI-lab-session-1/d1184441ea2c50fb30c2ac1e7371386c77d1f2aa/data/MRCLAM_Dataset6/Robot2_Measurement.dat
  - path: mrclam/MRCLAM_Dataset6/Robot2_Groundtruth.dat
    sha256: f81bb2b0a98d794169869d6c774732cea148b516b4ef1ad27dd3dde6ea47ff73
    url: https://raw.githubusercontent.com/ericguerrero/MUSI-lab-session-1/d1184441ea2c50fb30c2ac1e7371386c77d1f2aa/data/MRCLAM_Dataset6/Robot2_Groundtruth.dat
  - path: mrclam/MRCLAM_Dataset6/Robot3_Odometry.dat
    sha256: e31f3db4a0b1d3215598e783831d69e126429984f5396d1e7562592e963484af
    url: https://raw.githubusercontent.com/ericguerrero/MUSI-lab-session-1/d1184441ea2c50fb30c2ac1e7371386c77d1f2aa/data/MRCLAM_Dataset6/Robot3_Odometry.dat
  - path: mrclam/MRCLAM_Dataset6/Robot3_Measurement.dat
    sha256: 6cf848e54a6fc6975e7b8a286f32832cda74d066d035dc53890acdf6d28b0620
    url: https://raw.githubusercontent.com/ericguerrero/MUSI-lab-session-1/d1184441ea2c50fb30c2ac1e7371386c77d1f2aa/data/MRCLAM_Dataset6/Robot3_Measurement.dat
  - path: mrclam/MRCLAM_Dataset6/Robot3_Groundtruth.dat
    sha256: a5e1a9db0efbdfb8125941eb320c67e4abe5f3402d889960301e56a761d3a549
    url: https://raw.githubusercontent.com/ericguerrero/MUSI-lab-session-1/d1184441ea2c50fb30c2ac1e7371386c77d1f2aa/data/MRCLAM_Dataset6/Robot3_Groundtruth.dat
  - path: mrclam/MRCLAM_Dataset6/Robot4_Odometry.dat
    sha256: d368a6f73cd9ba93c2e7d68819020dadef80f039d1dc1c3185ed4fb4875f23eb
    url: https://raw.githubusercontent.com/ericguerrero/MUSI-lab-session-1/d1184441ea2c50fb30c2ac1e7371386c77d1f2aa/data/MRCLAM_Dataset6/Robot4_Odometry.dat
  - path: mrclam/MRCLAM_Dataset6/Robot4_Measurement.dat
    sha256: 46a529d7514a42f41d2fe7404eaf7b5a20ff370a9de380db8fb5936fbcec42b8
    url: https://raw.githubusercontent.com/ericguerrero/MUSI-lab-session-1/d1184441ea2c50fb30c2ac1e7371386c77d1f2aa/data/MRCLAM_Dataset6/Robot4_Measurement.dat
  - path: mrclam/MRCLAM_Dataset6/Robot4_Groundtruth.dat
    sha256: 6a74b0f86f1af5a92c0e8a45453abc8e034331b930366ac68be07a912080b66f
    url: https://raw.githubusercontent.com/ericguerrero/MUSI-lab-session-1/d1184441ea2c50fb30c2ac1e7371386c77d1f2aa/data/MRCLAM_Dataset6/Robot4_Groundtruth.dat
  - path: mrclam/MRCLAM_Dataset6/Robot5_Odometry.dat
    sha256: 93de21f8501797e0dfa4b209063bb911d027b7c6e7aa68528ebf21ca9238e1a0
    url: https://raw.githubusercontent.com/ericguerrero/MUSI-lab-session-1/d1184441ea2c50fb30c2ac1e7371386c77d1f2aa/data/MRCLAM_Dataset6/Robot5_Odometry.dat
  - path: mrclam/MRCLAM_Dataset6/Robot5_Measurement.dat
    sha256: fff2b646be38850c172420bebb80f99f9373e50eaff0726df102bcd99bbbde72
    url: https://raw.githubusercontent.com/ericguerrero/MUSI-lab-session-1/d1184441ea2c50fb30c2ac1e7371386c77d1f2aa/data/MRCLAM_Dataset6/Robot5_Measurement.dat
  - path: mrclam/MRCLAM_Dataset6/Robot5_Groundtruth.dat
    sha256: 853299dcbbec1d681a6a057f0624ae3207f4a40bb98ea9d1f1335f866abb095a
    url: https://raw.githubusercontent.com/ericguerrero/MUSI-lab-session-1/d1184441ea2c50fb30c2ac1e7371386c77d1f2aa/data/MRCLAM_Dataset6/Robot5_Groundtruth.dat
