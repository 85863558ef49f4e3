# Quality: the known-map protocol's patch generator trains 12 + 12 epochs (the curve in
# docs/results/quality/README.md still rose from 6 + 6 to 12 + 12); unseen places keep 3 + 3.
protocols:
  known_map:
    translation:
      methods:
        patch_pix2pix: {n_epochs: 12, n_epochs_decay: 12}
