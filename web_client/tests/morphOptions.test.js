// The interpolation choice before Run: the job request's fields, the controls, the session, and
// the quality line and advice after a job.

import { afterEach, beforeEach, describe, expect, it } from 'vitest';
import { ApiClient } from '../src/api/ApiClient.js';
import {
	DEFAULT_INTERPOLATION, INTERPOLATIONS, MorphOptions, jobInterpolation, jobQuality, jobRequestFields, normalizeMorphOptions, qualityAdvice, qualityLine,
} from '../src/jobs/MorphOptions.js';
import { SessionStore } from '../src/session/SessionStore.js';
import { installFakeDocument } from './support/fakeDom.js';

let restoreDocument;
beforeEach( () => {

	restoreDocument = installFakeDocument();

} );
afterEach( () => restoreDocument() );

const $ = ( id ) => document.getElementById( id );

function memoryStorage() {

	const m = new Map();
	return { getItem: ( k ) => ( m.has( k ) ? m.get( k ) : null ), setItem: ( k, v ) => m.set( k, String( v ) ), removeItem: ( k ) => m.delete( k ) };

}

describe( 'job request fields', () => {

	it( 'sends the interpolation always, pose_scale for rigid and arap, keyframes for arap when set', () => {

		expect( jobRequestFields( { interpolation: 'linear', poseScale: true } ) ).toEqual( { interpolation: 'linear' } );
		expect( jobRequestFields( { interpolation: 'rigid', poseScale: true } ) ).toEqual( { interpolation: 'rigid', pose_scale: true } );
		expect( jobRequestFields( { interpolation: 'rigid', keyframes: 9 } ) ).toEqual( { interpolation: 'rigid', pose_scale: false } );
		expect( jobRequestFields( { interpolation: 'arap', poseScale: false } ) ).toEqual( { interpolation: 'arap', pose_scale: false } );
		expect( jobRequestFields( { interpolation: 'arap', poseScale: true, keyframes: 33 } ) ).toEqual( { interpolation: 'arap', pose_scale: true, keyframes: 33 } );
		expect( DEFAULT_INTERPOLATION ).toBe( 'linear' ); // the server's default too
		expect( jobRequestFields( null ) ).toEqual( { interpolation: 'linear' } );

	} );

	it( 'reads junk as the default choice', () => {

		expect( normalizeMorphOptions( { interpolation: 'bezier', poseScale: 'yes', keyframes: 1 } ) ).toEqual( { interpolation: DEFAULT_INTERPOLATION, poseScale: false } );
		expect( normalizeMorphOptions( { interpolation: 'toString' } ).interpolation ).toBe( DEFAULT_INTERPOLATION );
		expect( normalizeMorphOptions( { keyframes: 1001 } ).keyframes ).toBeUndefined();
		expect( normalizeMorphOptions( { keyframes: 1000 } ).keyframes ).toBe( 1000 );

	} );

	it( 'ApiClient puts them into the POST /jobs body next to the feature file', async () => {

		const calls = [];
		const api = new ApiClient( 'http://h' );
		api.fetch = async ( url, init ) => {

			calls.push( { url, init } );
			return { ok: true, status: 202, text: async () => JSON.stringify( { id: 'j', state: 'queued' } ) };

		};
		await api.submitJob( 'ma', 'mb', { features: [ { a: 1, b: 2 } ], options: {} }, { interpolation: 'arap', pose_scale: true } );
		expect( JSON.parse( calls[ 0 ].init.body ) ).toEqual( { mesh_a: 'ma', mesh_b: 'mb', features: { features: [ { a: 1, b: 2 } ], options: {} }, interpolation: 'arap', pose_scale: true } );
		await api.submitJob( 'ma', 'mb', { features: [] } );
		expect( Object.keys( JSON.parse( calls[ 1 ].init.body ) ) ).toEqual( [ 'mesh_a', 'mesh_b', 'features' ] );

	} );

} );

describe( 'MorphOptions (the controls under Morph)', () => {

	it( 'shows the choice, turns fit scale off for linear, says what each does, and emits changes', () => {

		const options = new MorphOptions().bindControls();
		const radio = ( v ) => $( 'interpolation' ).querySelector( 'input[value="' + v + '"]' );
		expect( radio( DEFAULT_INTERPOLATION ).checked ).toBe( true );
		expect( $( 'interpolation-note' ).textContent ).toBe( INTERPOLATIONS[ DEFAULT_INTERPOLATION ].short );
		expect( $( 'interpolation-note' ).title ).toBe( INTERPOLATIONS[ DEFAULT_INTERPOLATION ].tip );
		const seen = [];
		options.on( 'change', ( v ) => seen.push( v ) );
		radio( 'linear' ).checked = true;
		radio( 'linear' ).dispatch( 'change' );
		expect( options.value.interpolation ).toBe( 'linear' );
		expect( $( 'pose-scale' ).disabled ).toBe( true );
		expect( $( 'interpolation-note' ).title ).toMatch( /^Linear: every point moves on a straight line .*tangents/ );
		expect( $( 'interpolation-note' ).textContent ).toBe( 'Straight paths plus your tangents; fast.' );
		radio( 'rigid' ).dispatch( 'change' );
		expect( $( 'pose-scale' ).disabled ).toBe( false );
		expect( $( 'interpolation-note' ).title ).toMatch( /pose between the feature points is rotated.*face different ways/ );
		$( 'pose-scale' ).checked = true;
		$( 'pose-scale' ).dispatch( 'change' );
		expect( options.requestFields() ).toEqual( { interpolation: 'rigid', pose_scale: true } );
		expect( seen ).toEqual( [ { interpolation: 'linear', poseScale: false }, { interpolation: 'rigid', poseScale: false }, { interpolation: 'rigid', poseScale: true } ] );
		expect( INTERPOLATIONS.arap.tip ).toMatch( /each triangle rotates and stretches as rigidly as possible.*volume.*slower/ );

	} );

	it( 'is kept in the session across a reload', () => {

		const storage = memoryStorage();
		const session = new SessionStore( storage );
		const options = new MorphOptions( session.state.morph ).bindControls();
		options.on( 'change', ( v ) => session.update( { morph: v } ) );
		options.set( { interpolation: 'rigid', poseScale: true } );
		const again = new SessionStore( storage );
		expect( again.state.morph ).toEqual( { interpolation: 'rigid', poseScale: true } );
		const restored = new MorphOptions( again.state.morph ).bindControls();
		expect( restored.requestFields() ).toEqual( { interpolation: 'rigid', pose_scale: true } );
		expect( $( 'interpolation' ).querySelector( 'input[value="rigid"]' ).checked ).toBe( true );
		expect( $( 'pose-scale' ).checked ).toBe( true );

	} );

} );

describe( 'quality after a job', () => {

	const q = ( volume, flipped, extra = {} ) => ( { samples: 17, volume_ratio_min: volume, volume_ratio_min_t: 0.5, flipped_faces_max: flipped, flipped_faces_max_t: 0.25, ...extra } );

	it( 'reads the line from stats.quality (rounded down, so "≥" holds; capped at 100%)', () => {

		expect( qualityLine( q( 0.8342, 0 ) ) ).toBe( 'volume kept ≥ 83% · 0 flipped triangles' );
		expect( qualityLine( q( 0.83, 1 ) ) ).toBe( 'volume kept ≥ 83% · 1 flipped triangle' );
		expect( qualityLine( q( 1.04, 2 ) ) ).toBe( 'volume kept ≥ 100% · 2 flipped triangles' );
		// with the flipped faces' share of the area (newer servers)
		expect( qualityLine( q( 0.9, 5, { flipped_area_max: 0.00042 } ) ) ).toBe( 'volume kept ≥ 90% · 5 flipped triangles (0.04% of the area)' );
		expect( qualityLine( q( 0.9, 5, { flipped_area_max: 0.0000001 } ) ) ).toBe( 'volume kept ≥ 90% · 5 flipped triangles (< 0.01% of the area)' );
		expect( qualityLine( q( 0.9, 0, { flipped_area_max: 0 } ) ) ).toBe( 'volume kept ≥ 90% · 0 flipped triangles' );
		expect( qualityLine( q( - 0.1, 0 ) ) ).toBe( 'volume kept ≥ 0% · 0 flipped triangles' );
		expect( qualityLine( null ) ).toBe( null );
		expect( jobQuality( { stats: { quality: q( 0.9, 0 ) } } ).volume_ratio_min ).toBe( 0.9 );
		expect( jobQuality( { stats: {} } ) ).toBe( null );
		expect( jobQuality( null ) ).toBe( null );
		expect( jobInterpolation( { stats: { interpolation: { mode: 'rigid' } } }, 'arap' ) ).toBe( 'rigid' );
		expect( jobInterpolation( { stats: {} }, 'arap' ) ).toBe( 'arap' );

	} );

	it( 'warns below half the volume or on a flip, saying what to try for the mode used', () => {

		expect( qualityAdvice( q( 0.5, 0 ), 'linear' ) ).toBe( null );
		// a collapse: rigid or arap from linear, arap from rigid, more pairs from arap
		expect( qualityAdvice( q( 0.49, 0 ), 'linear' ) ).toBe( 'The morph keeps only 49% of its volume at t = 0.50. Try rigid (when the meshes face different ways) or as-rigid-as-possible under Morph, then Run again.' );
		expect( qualityAdvice( q( 0.3, 0 ), 'rigid' ) ).toBe( 'The morph keeps only 30% of its volume at t = 0.50. Try as-rigid-as-possible under Morph, then Run again.' );
		expect( qualityAdvice( q( 0.3, 1 ), 'arap' ) ).toMatch( /^The morph keeps only 30% of its volume at t = 0\.50 and turns 1 triangle over at t = 0\.25\. More feature pairs .*Suggest pairs/ );
		// flips only: said with their area; small ones are slivers
		expect( qualityAdvice( q( 0.9, 3, { flipped_area_max: 0.008 } ), 'linear' ) ).toBe( 'The morph turns 3 triangles over at t = 0.25 (0.80% of the area). Small flips are mostly thin slivers of the merged mesh. When the meshes face different ways, try rigid or as-rigid-as-possible under Morph; feature pairs at corresponding places (Suggest pairs) help every mode.' );
		expect( qualityAdvice( q( 0.9, 3 ), 'rigid' ) ).toBe( 'The morph turns 3 triangles over at t = 0.25. Feature pairs at corresponding places (Suggest pairs) usually help; as-rigid-as-possible is another try.' );
		expect( qualityAdvice( q( 0.9, 3, { flipped_area_max: 0.169 } ), 'arap' ) ).toBe( 'The morph turns 3 triangles over at t = 0.25 (17% of the area). Feature pairs at corresponding places (Suggest pairs) usually help.' );
		expect( qualityAdvice( null, 'linear' ) ).toBe( null );

	} );

} );
