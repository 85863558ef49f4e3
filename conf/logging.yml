# The project's logging (Kedro reads conf/logging.yml unless KEDRO_LOGGING_CONFIG names another):
# Kedro's rich console logging, as without this file, plus one quieter logger.
version: 1

disable_existing_loggers: False

handlers:
  rich:
    class: kedro.logging.RichHandler
    rich_tracebacks: True

loggers:
  kedro:
    level: INFO
  # Kedro's typed-parameter check reads every node's annotations; the node modules import torch,
  # pandas and matplotlib only under TYPE_CHECKING (so `kedro` starts fast), and no node takes
  # typed parameters, so its "Could not extract type hints" warning (two per node, every run) says
  # nothing about this project
  kedro.validation.type_extractor:
    level: ERROR

root:
  handlers: [rich]
