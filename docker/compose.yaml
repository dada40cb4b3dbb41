# The dexgrasp stack with docker compose:
#   DEXGRASP_TOKEN=$(openssl rand -hex 16) docker compose -f docker/compose.yaml up --build
# Services bind 0.0.0.0 inside their containers, so each requires the bearer token (DEXGRASP_TOKEN).
# Ports and settings are the ones `dexgrasp up` uses (services/registry.py); tests/foundation/test_compose.py
# fails when the two drift apart.

x-dexgrasp: &dexgrasp
  build:
    context: ..
    dockerfile: docker/Dockerfile
  image: dexgrasp:latest
  restart: unless-stopped

services:
  redis:
    image: redis:7-alpine
    ports: ["6379:6379"]
    healthcheck:
      test: ["CMD", "redis-cli", "ping"]
      interval: 5s
      timeout: 2s
      retries: 10

  robot:
    <<: *dexgrasp
    command: ["robot"]
    ports: ["50051:50051", "8051:8051"]
    environment:
      DEXGRASP_ROBOT_HOST: 0.0.0.0
      DEXGRASP_ROBOT_GRPC_PORT: "50051"
      DEXGRASP_ROBOT_HTTP_PORT: "8051"
      DEXGRASP_ROBOT_AUTH_TOKEN: ${DEXGRASP_TOKEN:?set DEXGRASP_TOKEN}
    healthcheck:
      test: ["CMD", "python", "-m", "services.cli.main", "status", "--only", "robot", "--address", "127.0.0.1:50051"]
      interval: 5s
      timeout: 3s
      retries: 30

  planner:
    <<: *dexgrasp
    command: ["planner"]
    ports: ["50052:50052", "8052:8052"]
    environment:
      DEXGRASP_PLANNER_HOST: 0.0.0.0
      DEXGRASP_PLANNER_GRPC_PORT: "50052"
      DEXGRASP_PLANNER_HTTP_PORT: "8052"
      DEXGRASP_PLANNER_AUTH_TOKEN: ${DEXGRASP_TOKEN:?set DEXGRASP_TOKEN}
      DEXGRASP_PLANNER_BACKEND: embedded
      # For a VLM instead: DEXGRASP_PLANNER_BACKEND=openai, DEXGRASP_PLANNER_OPENAI_BASE_URL,
      # DEXGRASP_PLANNER_OPENAI_MODEL, DEXGRASP_PLANNER_OPENAI_API_KEY, DEXGRASP_PLANNER_COORDINATES.
    healthcheck:
      test: ["CMD", "python", "-m", "services.cli.main", "status", "--only", "planner", "--address", "127.0.0.1:50052"]
      interval: 5s
      timeout: 3s
      retries: 30

  perception:
    <<: *dexgrasp
    command: ["perception"]
    ports: ["50053:50053", "8053:8053"]
    environment:
      DEXGRASP_PERCEPTION_HOST: 0.0.0.0
      DEXGRASP_PERCEPTION_GRPC_PORT: "50053"
      DEXGRASP_PERCEPTION_HTTP_PORT: "8053"
      DEXGRASP_PERCEPTION_AUTH_TOKEN: ${DEXGRASP_TOKEN:?set DEXGRASP_TOKEN}
      DEXGRASP_PERCEPTION_SEGMENTER: classical
      # For SAM: DEXGRASP_PERCEPTION_SEGMENTER=sam and DEXGRASP_PERCEPTION_SAM_MODEL_DIR=/models/sam with the
      # weights mounted read-only (volumes: ["./models:/models:ro"]).
    healthcheck:
      test: ["CMD", "python", "-m", "services.cli.main", "status", "--only", "perception", "--address", "127.0.0.1:50053"]
      interval: 5s
      timeout: 3s
      retries: 30

  features:
    <<: *dexgrasp
    command: ["features"]
    ports: ["50054:50054", "8054:8054"]
    environment:
      DEXGRASP_FEATURES_HOST: 0.0.0.0
      DEXGRASP_FEATURES_GRPC_PORT: "50054"
      DEXGRASP_FEATURES_HTTP_PORT: "8054"
      DEXGRASP_FEATURES_AUTH_TOKEN: ${DEXGRASP_TOKEN:?set DEXGRASP_TOKEN}
      # The paper's encoders from local weights: DEXGRASP_FEATURES_HEAD_ENCODER=dinov2:/models/dinov2-vitb14 and
      # DEXGRASP_FEATURES_WRIST_ENCODER=dinov2:/models/dinov2-vitl14 with ./models mounted read-only.
    healthcheck:
      test: ["CMD", "python", "-m", "services.cli.main", "status", "--only", "features", "--address", "127.0.0.1:50054"]
      interval: 5s
      timeout: 3s
      retries: 30

  controller:
    <<: *dexgrasp
    command: ["controller"]
    ports: ["50055:50055", "8055:8055"]
    environment:
      DEXGRASP_CONTROLLER_HOST: 0.0.0.0
      DEXGRASP_CONTROLLER_GRPC_PORT: "50055"
      DEXGRASP_CONTROLLER_HTTP_PORT: "8055"
      DEXGRASP_CONTROLLER_AUTH_TOKEN: ${DEXGRASP_TOKEN:?set DEXGRASP_TOKEN}
      # Another checkpoint: DEXGRASP_CONTROLLER_CHECKPOINT=/models/controller with ./models mounted read-only.
    healthcheck:
      test: ["CMD", "python", "-m", "services.cli.main", "status", "--only", "controller", "--address", "127.0.0.1:50055"]
      interval: 5s
      timeout: 3s
      retries: 30

  orchestrator:
    <<: *dexgrasp
    command: ["orchestrator"]
    ports: ["50056:50056", "8056:8056"]
    depends_on:
      redis: {condition: service_healthy}
      robot: {condition: service_healthy}
      planner: {condition: service_healthy}
      perception: {condition: service_healthy}
      controller: {condition: service_healthy}
    environment:
      DEXGRASP_ORCHESTRATOR_HOST: 0.0.0.0
      DEXGRASP_ORCHESTRATOR_GRPC_PORT: "50056"
      DEXGRASP_ORCHESTRATOR_HTTP_PORT: "8056"
      DEXGRASP_ORCHESTRATOR_AUTH_TOKEN: ${DEXGRASP_TOKEN:?set DEXGRASP_TOKEN}
      DEXGRASP_ORCHESTRATOR_DEPENDENCY_TOKEN: ${DEXGRASP_TOKEN:?set DEXGRASP_TOKEN}
      DEXGRASP_ORCHESTRATOR_ROBOT: grpc://robot:50051
      DEXGRASP_ORCHESTRATOR_PLANNER: grpc://planner:50052
      DEXGRASP_ORCHESTRATOR_PERCEPTION: grpc://perception:50053
      DEXGRASP_ORCHESTRATOR_CONTROLLER: grpc://controller:50055
      # Tasks and their events in Redis: they survive a restart of the orchestrator.
      DEXGRASP_ORCHESTRATOR_STORE: redis://redis:6379/0
    healthcheck:
      test: ["CMD", "python", "-m", "services.cli.main", "status", "--only", "orchestrator", "--address", "127.0.0.1:50056"]
      interval: 5s
      timeout: 3s
      retries: 30
