report_html:
  type: text.TextDataset
  filepath: ${globals:data_root}/08_reporting/report.html
  metadata: {kedro-viz: {layer: 08_reporting}}
