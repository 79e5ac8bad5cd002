// REST calls to polymorphd (/api/v1, proto/openapi.yaml). Every failure becomes an ApiError with
// the server's { error: { code, message, details } } when it sent one, so the page can show the
// message and highlight the feature or patch that details name.

const PREFIX = 'ApiClient: ';

export class ApiError extends Error {

	constructor( status, code, message, details = null ) {

		super( message );
		this.name = 'ApiError';
		this.status = status;
		this.code = code;
		this.details = details;

	}

}

/** Turns a response body (text) and status into an ApiError. */
export function apiErrorFrom( status, text, what ) {

	try {

		const body = JSON.parse( text );
		if ( body && body.error ) return new ApiError( status, body.error.code || 'unknown', body.error.message || text, body.error.details || null );

	} catch ( e ) {

		// not JSON: fall through

	}

	return new ApiError( status, 'http_' + status, PREFIX + what + ' failed: HTTP ' + status + ( text ? ' ' + text.slice( 0, 200 ) : '' ) );

}

const FORMAT_BY_EXT = { glb: 'glb', gltf: 'gltf', obj: 'obj', ply: 'ply', off: 'off' };

export class ApiClient {

	constructor( baseUrl = '' ) {

		this.baseUrl = baseUrl.replace( /\/$/, '' );
		this.token = null;
		this.fetch = ( ...args ) => globalThis.fetch( ...args );

	}

	setBaseUrl( url ) {

		this.baseUrl = url.replace( /\/$/, '' );
		return this;

	}

	setToken( token ) {

		this.token = token || null;
		return this;

	}

	url( path ) {

		return this.baseUrl + '/api/v1' + path;

	}

	/** ws:// or wss:// URL of a job's stream. */
	streamUrl( jobId ) {

		const base = this.baseUrl || ( typeof location !== 'undefined' ? location.origin : 'http://localhost' );
		const u = new URL( base + '/api/v1/jobs/' + encodeURIComponent( jobId ) + '/stream' );
		u.protocol = u.protocol === 'https:' ? 'wss:' : 'ws:';
		// Browsers cannot set headers on a WebSocket: the token goes in the query.
		if ( this.token ) u.searchParams.set( 'access_token', this.token );
		return u.toString();

	}

	async request( method, path, { json, body, contentType, responseType = 'json', what } = {} ) {

		const headers = {};
		if ( this.token ) headers.Authorization = 'Bearer ' + this.token;
		if ( json !== undefined ) {

			headers[ 'Content-Type' ] = 'application/json';
			body = JSON.stringify( json );

		} else if ( contentType ) {

			headers[ 'Content-Type' ] = contentType;

		}

		let response;
		try {

			response = await this.fetch( this.url( path ), { method, headers, body } );

		} catch ( e ) {

			throw new ApiError( 0, 'network', PREFIX + ( what || method + ' ' + path ) + ': cannot reach the server (' + e.message + ')' );

		}

		if ( ! response.ok ) throw apiErrorFrom( response.status, await response.text(), what || method + ' ' + path );
		if ( responseType === 'arraybuffer' ) return response.arrayBuffer();
		if ( responseType === 'text' ) return response.text();
		if ( response.status === 204 ) return null;
		const text = await response.text();
		if ( ! text ) return null;
		try {

			return JSON.parse( text );

		} catch ( e ) {

			throw new ApiError( response.status, 'bad_response', PREFIX + ( what || path ) + ': the server sent invalid JSON' );

		}

	}

	// ---- meshes ---------------------------------------------------------------------------

	/** Stored meshes: an array of mesh records (id, name, vertices, faces, genus, ...). */
	async listMeshes() {

		const body = await this.request( 'GET', '/meshes', { what: 'listing meshes' } );
		if ( ! body || ! Array.isArray( body.meshes ) ) throw new ApiError( 200, 'bad_response', PREFIX + 'GET /meshes: no "meshes" array' );
		return body.meshes;

	}

	/** Uploads a mesh file (File, Blob or ArrayBuffer); name picks the format by extension. */
	async uploadMesh( data, name = '' ) {

		const ext = ( name.split( '.' ).pop() || '' ).toLowerCase();
		const format = FORMAT_BY_EXT[ ext ];
		const q = new URLSearchParams();
		if ( format ) q.set( 'format', format );
		if ( name ) q.set( 'name', name );
		const ct = { glb: 'model/gltf-binary', gltf: 'model/gltf+json', obj: 'model/obj', ply: 'application/x-ply', off: 'model/x-off' }[ format ] || 'application/octet-stream';
		return this.request( 'POST', '/meshes?' + q.toString(), { body: data, contentType: ct, what: 'uploading ' + ( name || 'mesh' ) } );

	}

	getMesh( id ) {

		return this.request( 'GET', '/meshes/' + encodeURIComponent( id ), { what: 'mesh ' + id } );

	}

	getGeometry( id ) {

		return this.request( 'GET', '/meshes/' + encodeURIComponent( id ) + '/geometry', { responseType: 'arraybuffer', what: 'geometry of mesh ' + id } );

	}

	/** Chain preview: { vertices: [ids], points: [[x,y,z]], length, ms }. */
	path( id, from, to ) {

		const json = { from, to };
		return this.request( 'POST', '/meshes/' + encodeURIComponent( id ) + '/path', { json, what: 'path ' + from + ' → ' + to } );

	}

	// ---- jobs -----------------------------------------------------------------------------

	/**
	 * Submits a morph job { mesh_a, mesh_b, features: featureFile, ...fields } (fields: the job's
	 * options, e.g. { interpolation, pose_scale, keyframes }); resolves to the Job (202).
	 */
	submitJob( meshA, meshB, featureFile, fields = {} ) {

		return this.request( 'POST', '/jobs', { json: { mesh_a: meshA, mesh_b: meshB, features: featureFile, ...fields }, what: 'submitting the job' } );

	}

	/**
	 * Suggested feature pairs (POST /jobs/suggest): from the pairs picked so far (the feature file),
	 * `count` more spread over A with their partners on B. Resolves to { suggestions: [{ feature,
	 * a: { vertex, point }, b: { vertex, point }, confidence }], features, alignment, ... }.
	 */
	async suggest( meshA, meshB, featureFile, count ) {

		const body = await this.request( 'POST', '/jobs/suggest', { json: { mesh_a: meshA, mesh_b: meshB, features: featureFile, count }, what: 'suggesting pairs' } );
		if ( ! body || ! Array.isArray( body.suggestions ) ) throw new ApiError( 200, 'bad_response', PREFIX + 'POST /jobs/suggest: no "suggestions" array' );
		return body;

	}

	/** Decomposition only: patches and per-face patch ids on both meshes. */
	decompose( meshA, meshB, featureFile ) {

		return this.request( 'POST', '/jobs/decompose', { json: { mesh_a: meshA, mesh_b: meshB, features: featureFile }, what: 'decomposition' } );

	}

	/** Every job, newest first (GET /jobs). */
	async listJobs() {

		const body = await this.request( 'GET', '/jobs', { what: 'listing jobs' } );
		if ( ! body || ! Array.isArray( body.jobs ) ) throw new ApiError( 200, 'bad_response', PREFIX + 'GET /jobs: no "jobs" array' );
		return body.jobs;

	}

	getJob( id ) {

		return this.request( 'GET', '/jobs/' + encodeURIComponent( id ), { what: 'job ' + id } );

	}

	cancelJob( id ) {

		return this.request( 'DELETE', '/jobs/' + encodeURIComponent( id ), { what: 'cancelling job ' + id } );

	}

	resultGlbUrl( id ) {

		return this.url( '/jobs/' + encodeURIComponent( id ) + '/result.glb' );

	}

	getResultGlb( id, revision ) {

		const q = revision ? '?revision=' + revision : '';
		return this.request( 'GET', '/jobs/' + encodeURIComponent( id ) + '/result.glb' + q, { responseType: 'arraybuffer', what: 'result of job ' + id } );

	}

	getResultDrc( id, revision ) {

		const q = revision ? '?revision=' + revision : '';
		return this.request( 'GET', '/jobs/' + encodeURIComponent( id ) + '/result.drc' + q, { responseType: 'arraybuffer', what: 'Draco result of job ' + id } );

	}

	/** New tangents/timing { trajectories: [...], options? }; resolves to the Job with its new revision. */
	putTrajectories( id, body ) {

		return this.request( 'PUT', '/jobs/' + encodeURIComponent( id ) + '/trajectories', { json: body, what: 'updating trajectories of job ' + id } );

	}

}
