# Several replicas of the reward server behind nginx (least-connections).
#   docker compose -f docker/compose.yaml up --build --scale vaora=3
# Trainers call http://<host>:8080 ; each replica runs one worker per core it is given.
services:
  vaora:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    environment:
      VAORA_WORKERS: "${VAORA_WORKERS:-2}"
      VAORA_EXPERT: "${VAORA_EXPERT:-dqn}"
      VAORA_QUEUE_LIMIT: "4096"
      VAORA_LOG_LEVEL: "INFO"
    volumes:
      # The Virtual Tools level files (research data, not in the image): shared/ beside the checkout.
      - "${VAORA_VTOOLS_LEVELS_DIR:-../../shared/reference/vtools/levels}:/data/vtools/levels:ro"
    deploy:
      replicas: 3
      resources:
        limits:
          cpus: "2"
    stop_grace_period: 40s   # graceful shutdown finishes accepted work (VAORA_GRACEFUL_TIMEOUT_S = 30)
    restart: unless-stopped
    expose:
      - "8000"

  lb:
    image: nginx:1.27-alpine
    volumes:
      - ./nginx.conf:/etc/nginx/nginx.conf:ro
    ports:
      - "8080:8080"
    depends_on:
      vaora:
        condition: service_healthy
    restart: unless-stopped
