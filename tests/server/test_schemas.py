"""Every REST route names its response model, so the OpenAPI page documents each body; statuses are enums there."""

from fastapi.routing import APIRoute

from server.app import create_app
from server.config import Settings
from server.routes import admin, games, pages, participant


def openapi(tmp_path):
    app = create_app(Settings(database_url=f"sqlite:///{tmp_path / 'db.sqlite3'}", admin_secret="s"))
    return app, app.openapi()


def refers_to_a_model(schema):
    """A schema that is, or is a list or map of, a named model."""
    return isinstance(schema, dict) and ("$ref" in schema or any(
        refers_to_a_model(schema.get(key)) for key in ("items", "additionalProperties")))


def test_every_rest_route_documents_its_response_model(tmp_path):
    app, spec = openapi(tmp_path)
    documented = {(path, method) for path, item in spec["paths"].items() for method in item}
    routes = {(route.path, method.lower()) for module in (admin, games, pages, participant)
              for route in module.router.routes if isinstance(route, APIRoute) and route.include_in_schema
              for method in route.methods}
    assert routes == documented and len(routes) > 30
    for path, method in sorted(documented):
        content = spec["paths"][path][method]["responses"]["200"]["content"]
        if "application/zip" in content or "text/csv" in content:  # the exports and the completions list
            continue
        assert refers_to_a_model(content["application/json"]["schema"]), (method, path)


def test_statuses_are_listed_as_enums(tmp_path):
    schemas = openapi(tmp_path)[1]["components"]["schemas"]
    assert schemas["GameStatus"]["enum"] == ["running", "finished", "ended"]
    assert schemas["RunStatus"]["enum"] == ["open", "closed"]
    assert "abandoned" in schemas["TeamStatus"]["enum"] and "no_match" in schemas["ParticipantStatus"]["enum"]
    assert schemas["Trajectory"]["properties"]["status"] == {"$ref": "#/components/schemas/GameStatus"}
