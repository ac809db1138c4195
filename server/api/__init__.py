"""The HTTP layer: dependencies, error mapping, middleware and one router per resource."""
