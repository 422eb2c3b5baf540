# RoboFlow: the package and the built editor, serving on port 8000.

FROM node:20-slim AS editor
WORKDIR /web
COPY web/package.json web/package-lock.json ./
RUN npm ci --no-audit --no-fund
COPY web/ ./
RUN npx tsc --noEmit && npx vite build

FROM python:3.11-slim
ENV PYTHONDONTWRITEBYTECODE=1 PYTHONUNBUFFERED=1
WORKDIR /app
COPY pyproject.toml README.md ./
COPY roboflow ./roboflow
RUN pip install --no-cache-dir .
COPY programs ./programs
COPY --from=editor /web/dist ./web/dist

EXPOSE 8000
# Any address but 127.0.0.1 requires ROBOFLOW_TOKEN to be set: docker run -e ROBOFLOW_TOKEN=...
CMD ["roboflow", "serve", "--host", "0.0.0.0", "--port", "8000", "--programs", "/app/programs", "--editor", "/app/web/dist"]
