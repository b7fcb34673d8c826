"""``GET /metrics``: the service's numbers in Prometheus' text format (see app/metrics.py)."""

from __future__ import annotations

from fastapi import APIRouter, Request, Response

from app.metrics import CONTENT_TYPE

__all__ = ["router"]

router = APIRouter(tags=["metrics"])


@router.get("/metrics", summary="Prometheus metrics: plan latency, queue depth, rejections, cancellations, sizes",
            response_class=Response,
            responses={200: {"description": "Prometheus' text exposition format",
                             "content": {"text/plain": {"schema": {"type": "string"}}}}})
def metrics(request: Request) -> Response:
    return Response(request.app.state.metrics.render(), media_type=CONTENT_TYPE)
