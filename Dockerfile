# The planner CLI in a slim image. The service (gpso serve) is added with the service issue.
FROM python:3.11-slim
WORKDIR /app
COPY pyproject.toml README.md ./
COPY backend ./backend
COPY scenarios ./scenarios
RUN pip install --no-cache-dir . && useradd --create-home gpso
USER gpso
ENV GPSO_SCENARIO_DIR=/app/scenarios
ENTRYPOINT ["gpso"]
CMD ["plan", "demo-terrain", "--preset", "quick"]
