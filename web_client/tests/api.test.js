import { describe, expect, it } from 'vitest';
import { ApiClient, ApiError } from '../src/api/ApiClient.js';
import { Playback } from '../src/morph/Playback.js';

function fakeFetch( answers ) {

	const calls = [];
	const fn = async ( url, init ) => {

		calls.push( { url, init } );
		const a = answers.shift();
		return {
			ok: a.status >= 200 && a.status < 300,
			status: a.status,
			text: async () => ( typeof a.body === 'string' ? a.body : JSON.stringify( a.body ) ),
			arrayBuffer: async () => new Uint8Array( [ 1, 2, 3 ] ).buffer,
		};

	};

	return { fn, calls };

}

describe( 'ApiClient', () => {

	it( 'sends the job request of job-request.schema.json with the bearer token', async () => {

		const api = new ApiClient( 'http://h:1/' ).setToken( 'T' );
		const f = fakeFetch( [ { status: 202, body: { id: 'j', state: 'queued' } } ] );
		api.fetch = f.fn;
		const job = await api.submitJob( 'a'.repeat( 32 ), 'b'.repeat( 32 ), { features: [ { a: 1, b: 2 } ], options: {} } );
		expect( job.id ).toBe( 'j' );
		expect( f.calls[ 0 ].url ).toBe( 'http://h:1/api/v1/jobs' );
		expect( f.calls[ 0 ].init.method ).toBe( 'POST' );
		expect( f.calls[ 0 ].init.headers.Authorization ).toBe( 'Bearer T' );
		expect( JSON.parse( f.calls[ 0 ].init.body ) ).toEqual( { mesh_a: 'a'.repeat( 32 ), mesh_b: 'b'.repeat( 32 ), features: { features: [ { a: 1, b: 2 } ], options: {} } } );

	} );

	it( 'turns the error body into an ApiError with code and details', async () => {

		const api = new ApiClient();
		const f = fakeFetch( [ { status: 422, body: { error: { code: 'patch_not_disk', message: 'patch 3 is not a disk', details: { patch: 3 } } } } ] );
		api.fetch = f.fn;
		const e = await api.decompose( 'a', 'b', { features: [] } ).catch( ( x ) => x );
		expect( e ).toBeInstanceOf( ApiError );
		expect( e.status ).toBe( 422 );
		expect( e.code ).toBe( 'patch_not_disk' );
		expect( e.details ).toEqual( { patch: 3 } );
		expect( e.message ).toBe( 'patch 3 is not a disk' );

	} );

	it( 'names the request when the server sends no error body or cannot be reached', async () => {

		const api = new ApiClient();
		api.fetch = fakeFetch( [ { status: 502, body: 'Bad Gateway' } ] ).fn;
		await expect( api.getJob( 'x' ) ).rejects.toThrow( 'ApiClient: job x failed: HTTP 502 Bad Gateway' );
		api.fetch = async () => {

			throw new TypeError( 'fetch failed' );

		};

		const e = await api.listMeshes().catch( ( x ) => x );
		expect( e.code ).toBe( 'network' );
		expect( e.message ).toMatch( /ApiClient: listing meshes: cannot reach the server/ );

	} );

	it( 'uploads with the format from the file name and lists meshes', async () => {

		const api = new ApiClient();
		const f = fakeFetch( [ { status: 201, body: { id: 'm' } }, { status: 200, body: { meshes: [ { id: 'm' } ] } } ] );
		api.fetch = f.fn;
		await api.uploadMesh( new ArrayBuffer( 4 ), 'spot.OBJ' );
		expect( f.calls[ 0 ].url ).toBe( '/api/v1/meshes?format=obj&name=spot.OBJ' );
		expect( f.calls[ 0 ].init.headers[ 'Content-Type' ] ).toBe( 'model/obj' );
		expect( await api.listMeshes() ).toEqual( [ { id: 'm' } ] );

	} );

	it( 'builds the stream URL with the token as access_token', () => {

		const api = new ApiClient( 'https://example.test:8443' ).setToken( 's3cret' );
		expect( api.streamUrl( 'ab' ) ).toBe( 'wss://example.test:8443/api/v1/jobs/ab/stream?access_token=s3cret' );

	} );

} );

describe( 'Playback', () => {

	it( 'advances, loops and ping-pongs', () => {

		const p = new Playback();
		const seen = [];
		p.onChange( ( t ) => seen.push( t ) );
		p.duration = 2;
		p.setRepeat( 'loop' ).play();
		p.tick( 1 );
		expect( p.time ).toBeCloseTo( 0.5, 12 );
		p.tick( 1.5 );
		expect( p.time ).toBeCloseTo( 0.25, 12 );
		p.setRepeat( 'pingpong' ).seek( 0.9 ).play();
		p.tick( 0.4 );
		expect( p.time ).toBeCloseTo( 0.9, 12 ); // 0.9 + 0.2 = 1.1 -> reflected to 0.9
		p.setSpeed( 2 ).tick( 0.2 );
		expect( p.time ).toBeCloseTo( 0.7, 12 );
		p.setRepeat( 'once' ).seek( 0.8 ).play();
		p.tick( 2 );
		expect( p.time ).toBe( 1 );
		expect( p.playing ).toBe( false );
		expect( seen.length ).toBeGreaterThan( 4 );
		expect( () => p.setRepeat( 'bounce' ) ).toThrow( 'Playback: unknown repeat mode "bounce"' );

	} );

	it( 'does not move while paused', () => {

		const p = new Playback().seek( 0.3 );
		expect( p.tick( 5 ) ).toBe( false );
		expect( p.time ).toBeCloseTo( 0.3, 12 );

	} );

} );
