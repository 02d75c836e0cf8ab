# openapi-python-client: the metrics' OpenMetrics text is text, as far as a client is concerned.
content_type_overrides:
  application/openmetrics-text: text/plain
