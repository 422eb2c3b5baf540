# RoboFlow server image: the package (and, once it exists, the built editor).
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 PYTHONUNBUFFERED=1
WORKDIR /app

COPY pyproject.toml README.md ./
COPY roboflow ./roboflow
RUN pip install --no-cache-dir .

COPY programs ./programs

EXPOSE 8000
# Any address but 127.0.0.1 requires ROBOFLOW_TOKEN to be set (see docs).
CMD ["roboflow", "serve", "--host", "0.0.0.0", "--port", "8000", "--programs", "/app/programs"]
