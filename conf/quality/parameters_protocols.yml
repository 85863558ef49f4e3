# Quality: the known-map protocol's patch generator trains 12 + 12 epochs (the curve in
# docs/results/quality/README.md still rose from 6 + 6 to 12 + 12); unseen places keep 3 + 3.
# Global pix2pix and the ToDayGAN-style model are left out of the known map here, to keep the
# profile near its budget (under unseen places they reach 0.1-0.2 verified matches per patch and
# localize no night frame on the map); conf/paper runs every method under both protocols.
protocols:
  known_map:
    translation:
      enabled: [patch_pix2pix, histogram_matching, clahe, gamma_clahe]
      methods:
        patch_pix2pix: {n_epochs: 12, n_epochs_decay: 12}
